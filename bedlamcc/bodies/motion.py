"""Poses from SMPL-X motion files.

Formats read (npz; other keys are ignored):

- AMASS and BEDLAM motion sequences: ``poses`` (T, 165) SMPL-X or (T, 156) SMPL+H
  axis-angle, with ``trans``, ``betas``, ``gender`` beside it.
- BEDLAM label files: ``pose_world`` (N, 165) (any leading shape).

Only the first 66 values are used: the pelvis orientation and the 21 body joints, which SMPL+H
and SMPL-X share; hands come from the body model's default. Betas and gender in the files are
ignored (they describe the capture subject, for AMASS in another model), so shapes stay the
body model's own. The files' world frames differ (AMASS is Z-up, SMPL-X Y-up), so each file's
up axis is detected as the world axis the pelvis's up direction points along (median over its
frames); the pelvis orientation is turned to SMPL-X's Y-up and its heading (the rotation about
up) removed, because ``BodySample.yaw`` sets it. The tilt is kept.

The same poses drive both backends: Anny receives them through its SMPL-X joint mapping.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from bedlamcc.errors import MotionFileError

_POSE_KEYS = ("poses", "pose_world")
_WIDTHS = (156, 165)
_AXES = np.concatenate([np.eye(3), -np.eye(3)])


class MotionFormatError(MotionFileError):
    """A motion file in no known format (message names the file and the keys found)."""


def _read_body_poses(path: Path) -> np.ndarray:
    """(T, 22, 3) raw body poses of a motion file, in the file's own world frame."""
    try:
        return _read_npz_poses(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        if isinstance(error, MotionFormatError):
            raise
        raise MotionFormatError(f"{path}: not a readable motion npz ({error}); only plain "
                                f"numeric arrays are read, never pickled objects") from None


def _read_npz_poses(path: Path) -> np.ndarray:
    with np.load(path, allow_pickle=False) as data:
        keys = sorted(data.files)
        key = next((k for k in _POSE_KEYS if k in data.files), None)
        if key is None:
            raise MotionFormatError(
                f"{path}: unknown motion format, expected an AMASS/BEDLAM SMPL-X npz with "
                f"'poses' (T, 156 or 165) or a BEDLAM label npz with 'pose_world' (N, 165); "
                f"found keys {keys}")
        poses = data[key]
    if poses.ndim < 2 or poses.shape[-1] not in _WIDTHS or poses.size == 0:
        raise MotionFormatError(f"{path}: '{key}' has shape {poses.shape}, expected "
                                f"(frames, 156 or 165); keys found {keys}")
    return poses.reshape(-1, poses.shape[-1])[:, :66].reshape(-1, 22, 3).astype(np.float64)


def upright(poses: np.ndarray) -> np.ndarray:
    """Poses with the pelvis orientation in SMPL-X's Y-up frame, heading removed (see the
    module docstring)."""
    root = Rotation.from_rotvec(poses[:, 0])
    up = np.median(root.apply([0.0, 1.0, 0.0]), axis=0)
    file_up = _AXES[np.argmax(_AXES @ up)]
    to_y_up = _align(file_up, np.array([0.0, 1.0, 0.0]))
    root = to_y_up * root
    forward = root.apply([0.0, 0.0, 1.0])
    heading = np.arctan2(forward[:, 0], forward[:, 2])
    root = Rotation.from_rotvec(-heading[:, None] * np.array([0.0, 1.0, 0.0])) * root
    out = poses.copy()
    out[:, 0] = root.as_rotvec()
    return out


def _align(a: np.ndarray, b: np.ndarray) -> Rotation:
    """A rotation taking unit axis ``a`` onto unit axis ``b`` (half a turn about x if opposite)."""
    axis = np.cross(a, b)
    if np.linalg.norm(axis) < 1e-9:
        return Rotation.identity() if a @ b > 0 else Rotation.from_rotvec([np.pi, 0.0, 0.0])
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.arccos(np.clip(a @ b, -1, 1)))


def load_motion(path: str | Path) -> np.ndarray:
    """(T, 22, 3) upright SMPL-X body poses (radians) of one motion file."""
    path = Path(path)
    if not path.is_file():
        raise MotionFileError(f"motion file not found: {path}")
    return upright(_read_body_poses(path))


class MotionPoses:
    """Draws (pose, "motion", {"file", "frame"}) uniformly over all frames of ``files``."""

    def __init__(self, files: list[Path]) -> None:
        self.files = [str(f) for f in files]
        self.motions = [load_motion(f) for f in files]
        self.ends = np.cumsum([len(m) for m in self.motions])

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, str, dict]:
        index = int(rng.integers(self.ends[-1]))
        k = int(np.searchsorted(self.ends, index, side="right"))
        frame = index - (int(self.ends[k - 1]) if k else 0)
        return self.motions[k][frame].copy(), "motion", {"file": self.files[k], "frame": frame}
