"""Body models and poses: Anny (free, default) or SMPL-X (the user's model file), posed with
procedural SMPL-X-convention poses or motion files, placed on the ground in the world.

Frames, units and pose conventions: see ``bedlamcc.bodies.base``.
"""

from __future__ import annotations

import functools

from bedlamcc.bodies.base import (
    JOINT_NAMES,
    JOINT_PARENTS,
    PART_NAMES,
    SPINE_CHAIN,
    BodyMesh,
    BodyModel,
    BodySample,
)
from bedlamcc.bodies.config import AnnyConfig, BodyConfig, PoseConfig, SmplxConfig
from bedlamcc.bodies.poses import make_pose_source

__all__ = [
    "JOINT_NAMES", "JOINT_PARENTS", "PART_NAMES", "SPINE_CHAIN", "AnnyConfig", "BodyConfig",
    "BodyMesh", "BodyModel", "BodySample", "PoseConfig", "SmplxConfig", "make_body_model",
]


def make_body_model(cfg: BodyConfig) -> BodyModel:
    """The body model of a ``body:`` config, built once per process and config (Anny's
    construction is slow; the same object comes back for an equal config)."""
    return _cached_model(cfg.model_dump_json())


@functools.lru_cache(maxsize=8)
def _cached_model(cfg_json: str) -> BodyModel:
    cfg = BodyConfig.model_validate_json(cfg_json)
    pose_source = make_pose_source(cfg.pose)
    if cfg.model == "smplx":
        from bedlamcc.bodies.smplx_backend import SmplxBodyModel

        return SmplxBodyModel(cfg.smplx, pose_source)
    from bedlamcc.bodies.anny_backend import AnnyBodyModel

    return AnnyBodyModel(cfg.anny, pose_source)
