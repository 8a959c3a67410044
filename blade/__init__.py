"""BLADE: pelvis-depth and pose networks, camera solver, metrics (see README and docs/CONTRACTS.md)."""
