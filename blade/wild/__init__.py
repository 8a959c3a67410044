"""BLADE on photographs: reading images, person masks (MediaPipe or the user's), prediction."""
