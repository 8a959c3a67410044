"""The joints every 2D source gives: the 22 SMPL-X joints but spine1-3 and the collars, which
MediaPipe has no landmark for (``blade.wild.landmarks``). The lifter reads these by default and
``blade eval-keypoints`` scores these."""
from __future__ import annotations

import numpy as np

from bedlamcc.skeleton import JOINT_NAMES

SOURCE_JOINTS: tuple[str, ...] = tuple(name for name in JOINT_NAMES
                                       if not name.startswith(("spine", "left_collar", "right_collar")))
"""The 17 joints every 2D source gives, in ``JOINT_NAMES`` order."""


def twin_pairs(names: tuple[str, ...]) -> np.ndarray:
    """(P, 2) positions in ``names`` of each ``left_*`` joint and its ``right_*`` twin."""
    return np.array([(i, names.index(name.replace("left", "right")))
                     for i, name in enumerate(names) if name.startswith("left_")])
