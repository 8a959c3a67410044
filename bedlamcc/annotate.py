"""Assemble a sample's labels from its spec, its posed body, its camera and its rendered mask."""
from __future__ import annotations

import numpy as np

from bedlamcc.bodies import BodyMesh
from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.labels import SampleLabels
from bedlamcc.lens import Lens, project
from bedlamcc.spec import CameraPose, SampleSpec
from bedlamcc.visibility import joint_flags


def mask_bbox(mask: np.ndarray) -> list[int] | None:
    """[x0, y0, x1, y1] (x1, y1 exclusive) of a boolean mask, None when empty."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    return [int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1]


def make_labels(cfg: DatasetConfig, spec: SampleSpec, mesh: BodyMesh, pose: CameraPose,
                seg: np.ndarray, depth: np.ndarray, device: str) -> SampleLabels:
    """The labels of one rendered sample; ``seg`` and ``depth`` are its rendered passes."""
    R, t = np.asarray(pose.labels.R), np.asarray(pose.labels.t)
    joints_cam = mesh.joints.astype(float) @ R.T + t
    lens = Lens.from_record(pose.labels.lens)
    joints_2d = project(joints_cam, lens, pose.labels.K, cfg.render.resolution)[0]
    flags = joint_flags(joints_cam, joints_2d, cfg.render.resolution, depth, seg, lens=lens)
    return SampleLabels(
        key=spec.key,
        index=spec.index,
        split=spec.split,
        dataset_seed=spec.dataset_seed,
        image_size=list(cfg.render.resolution),
        camera=pose.labels,
        T=[float(v) for v in pose.T],
        tz=pose.tz,
        bbox=mask_bbox(seg > 0),
        body={**spec.body.to_dict(), "identity": spec.identity},
        lighting=spec.lighting,
        appearance=spec.appearance,
        render={"engine": "CYCLES", "samples": cfg.render.samples, "seed": spec.render_seed,
                "denoise": cfg.render.denoise, "device": device,
                "distance_band": "near" if spec.camera.is_near else "far"},
        vertices_world=mesh.vertices.astype(np.float32),
        joints_world=mesh.joints.astype(np.float32),
        joints_cam=joints_cam.astype(np.float32),
        joints_2d=joints_2d.astype(np.float32),
        joints_in_front=flags["in_front"],
        joints_in_image=flags["in_image"],
        joints_visible=flags["visible"],
    )
