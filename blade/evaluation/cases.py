"""The evaluation's inputs per image: the split's records in order, and each image's
:class:`~blade.evaluation.rows.SampleCase` (network outputs and labels), shared by the scoring
pipeline and the report's overlays."""
from __future__ import annotations

import itertools

import numpy as np

from blade.evaluation.rows import SampleCase, mesh_requests


def split_records(source, split: str, limit: int | None):
    """Raw records of ``split`` in shard order (the first ``limit``)."""
    records = (r for unit in source.units(split) for r in source.records(unit)
               if source.split_of(r) == split)
    return itertools.islice(records, limit)


def make_cases(samples: list[dict], networks, rows) -> list[SampleCase]:
    """Run the networks on a chunk of decoded samples and gather each sample's inputs."""
    before = networks.seconds
    masks, mask_ious = networks.person_masks(samples)
    tz = {"pred": networks.predicted_tz(samples, masks),
          "gt": np.array([s["labels"].tz for s in samples], np.float64)}
    meshes = {}
    for mesh, tz_kind in mesh_requests(rows):
        meshes[(mesh, tz_kind)] = networks.meshes(samples, mesh, tz["gt" if tz_kind == "-" else tz_kind])
    share = (networks.seconds - before) / max(1, len(samples))
    cases = []
    for i, sample in enumerate(samples):
        labels = sample["labels"]
        gt_vertices, gt_joints = meshes[("gt", "-")][i] if ("gt", "-") in meshes else \
            networks.meshes([sample], "gt", tz["gt"][i:i + 1])[0]
        cases.append(SampleCase(
            key=sample["key"], tz={k: float(v[i]) for k, v in tz.items()},
            meshes={k: v[i] for k, v in meshes.items()}, K=labels.K, T=np.asarray(labels.T, float),
            joints_rel=gt_joints, vertices_rel=gt_vertices, seg=np.asarray(sample["seg"]),
            solver_mask=masks[i], mask_iou=mask_ious[i], network_seconds=share,
            **dict(zip(("uv", "uv_valid"), networks.lifter_joints(sample)))))
    return cases
