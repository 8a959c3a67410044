"""2D joints from the image: a small heatmap CNN trained from scratch on the shards' 2D joints
(:mod:`.net`, :mod:`.task`), on the person crop."""
