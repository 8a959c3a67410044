"""The methods (rows) of the end-to-end table and how one sample is scored under each.

A row is a combination of where Tz comes from (``pred``: F^Tz, or the ``--tz`` choice; ``gt``),
which mesh is placed (``pose``: F^pose with that row's Tz; ``base``: the unconditioned base
network; ``gt``: the label mesh) and which camera places it (``blade``: the silhouette solver;
``pnp``: perspective-n-point of the mesh's joints on the sample's 2D joints with the row's Tz as
prior, :mod:`blade.camera.pnp`, the silhouette solver where it fails; ``f5000``, ``zolly``,
``cliff``: the heuristics of :mod:`blade.camera.baselines`). Meshes are
pelvis-relative in camera axes (metres), as :class:`blade.pose.body_layer.BodyLayer` returns them.

Metrics per sample (:func:`score`): E_Tz = |T_z - Tz_gt| (m), E_1/Tz = |1/T_z - 1/Tz_gt| (1/m),
E_Txy = ||T_xy - T_xy_gt|| (m), E_f = |f - f_gt| / f_gt (percent), MPJPE and PA-MPJPE over the 22
joints (pelvis-relative; Procrustes per sample; mm), PVE over all vertices (pelvis-relative,
mm), mIoU (the placed mesh's silhouette against the GT person mask, percent) and P-mIoU (the 24
body parts pooled per sample, percent), ``seconds``: the camera's own time plus this sample's
share of the network time, and ``mask_IoU``: the person mask F^Tz and the solver were given
against the GT mask (percent; 100 unless the masks come from MediaPipe, 0 where it found none).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from bedlamcc.raster import rasterize_parts
from bedlamcc.threads import torch_threads
from blade.camera.evaluate import METHODS
from blade.camera.pnp import solve_focal_translation
from blade.camera.solver import solution_for
from blade.metrics import (
    depth_error,
    focal_error,
    inverse_depth_error,
    mask_iou_percent,
    mpjpe,
    pa_mpjpe,
    part_iou,
    pve,
    translation_xy_error,
)

METRIC_NAMES = ("E_Tz", "E_1/Tz", "E_Txy", "E_f", "PA-MPJPE", "MPJPE", "PVE", "mIoU", "P-mIoU",
                "seconds")
"""Columns of the paper's Table A1 (in its order), plus seconds per image."""


@dataclass(frozen=True)
class Row:
    """One method of the table (see the module docstring)."""

    name: str
    tz: str
    mesh: str
    camera: str

    def as_dict(self) -> dict:
        return asdict(self)


PNP_ROW = "BLADE, PnP camera of the lifted joints"


def table_rows(has_base: bool, has_joints: bool = False) -> list[Row]:
    """The rows in table order: BLADE, its PnP-camera variant (``has_joints``: a lifter on 2D
    joints), its base-network variant, the heuristic cameras on BLADE's mesh, then the oracles
    that isolate each error source."""
    rows = [Row("BLADE", "pred", "pose", "blade")]
    if has_joints:
        rows.append(Row(PNP_ROW, "pred", "pose", "pnp"))
    if has_base:
        rows.append(Row("BLADE with the base F^pose (no Tz)", "pred", "base", "blade"))
    rows += [
        Row("f = 5000 px, weak perspective", "pred", "pose", "f5000"),
        Row("Zolly f = s·b·Tz/2", "pred", "pose", "zolly"),
        Row("CLIFF f = √(W² + H²)", "pred", "pose", "cliff"),
        Row("oracle: GT Tz", "gt", "pose", "blade"),
        Row("oracle: GT pose and shape", "pred", "gt", "blade"),
        Row("oracle: GT Tz, pose and shape (solver only)", "gt", "gt", "blade"),
    ]
    return rows


def mesh_requests(rows: list[Row]) -> list[tuple[str, str]]:
    """The distinct (mesh, tz) pairs the rows need, networks first."""
    return list(dict.fromkeys((row.mesh, row.tz if row.mesh != "gt" else "-") for row in rows))


@dataclass
class SampleCase:
    """Everything the cameras and metrics need for one sample (numpy, picklable for workers).

    ``meshes[(mesh, tz)] = (vertices (V, 3), joints (22, 3))`` pelvis-relative in camera axes;
    ``tz`` = {"pred": m, "gt": m}; ``labels``: K (3, 3) px, T (3,) m, joints_rel (22, 3) m,
    vertices_rel (V, 3) m of the ground truth; ``seg`` (H, W) uint8 part map (0 background);
    ``network_seconds``: this sample's share of the networks' time; ``uv`` (22, 2) px and
    ``uv_valid`` (22,) the 2D joints a lifter was given (None without a lifter)."""

    key: str
    tz: dict
    meshes: dict
    K: np.ndarray
    T: np.ndarray
    joints_rel: np.ndarray
    vertices_rel: np.ndarray
    seg: np.ndarray
    solver_mask: np.ndarray
    mask_iou: float = 100.0
    network_seconds: float = 0.0
    uv: np.ndarray | None = None
    uv_valid: np.ndarray | None = None


def place(case: SampleCase, row: Row, faces: np.ndarray):
    """The camera of ``row`` for this sample: (solution, seconds)."""
    vertices, joints = case.meshes[(row.mesh, row.tz if row.mesh != "gt" else "-")]
    start = time.perf_counter()
    solution = pnp_camera(case, vertices, joints, faces, case.tz[row.tz]) if row.camera == "pnp" else None
    if solution is None:
        solution = METHODS["blade" if row.camera == "pnp" else row.camera](vertices, faces, case.solver_mask,
                                                                             case.tz[row.tz])
    return solution, time.perf_counter() - start


def pnp_camera(case: SampleCase, vertices: np.ndarray, joints: np.ndarray, faces: np.ndarray, tz: float):
    """The PnP camera of ``joints`` on the case's 2D joints with Tz ``tz`` as prior, as a
    :class:`blade.camera.solver.CameraSolution`; None without 2D joints or a solution."""
    if case.uv is None:
        return None
    principal = np.asarray(case.K)[:2, 2]
    camera = solve_focal_translation(joints, case.uv, case.uv_valid, principal, tz_prior=tz, prior_weight=1.0)
    if camera is None:
        return None
    return solution_for(vertices, faces, case.solver_mask, camera.f, camera.T, principal)


def score(case: SampleCase, row: Row, faces: np.ndarray, vertex_part: np.ndarray) -> dict:
    """One result row: ``row``'s camera and mesh for ``case`` against its labels."""
    solution, seconds = place(case, row, faces)
    vertices, joints = case.meshes[(row.mesh, row.tz if row.mesh != "gt" else "-")]
    H, W = case.seg.shape
    parts = rasterize_parts(vertices + solution.T, faces, solution.K, H, W, vertex_part)
    tz, tz_gt = solution.T[2], case.T[2]
    zero = np.zeros((1, 3))
    return {
        "key": case.key, "method": row.name, "tz_gt": float(tz_gt), "tz_input": float(case.tz[row.tz]),
        "f_px": float(solution.f_px), "f_gt": float(case.K[0, 0]), "T": solution.T.tolist(),
        "E_Tz": depth_error([tz], [tz_gt]).item(),
        "E_1/Tz": inverse_depth_error([tz], [tz_gt]).item(),
        "E_Txy": translation_xy_error(solution.T[None], case.T[None]).item(),
        "E_f": focal_error([solution.f_px], [case.K[0, 0]]).item(),
        "PA-MPJPE": pa_mpjpe(joints[None], case.joints_rel[None]).item(),
        "MPJPE": mpjpe(joints[None], case.joints_rel[None]).item(),
        "PVE": pve(vertices[None], case.vertices_rel[None], zero, zero).item(),
        "mIoU": mask_iou_percent(parts > 0, case.seg > 0).item(),
        "P-mIoU": part_iou(parts[None], case.seg[None]).item(),
        "seconds": seconds + case.network_seconds,
        "mask_IoU": case.mask_iou,
    }


def score_case(job: tuple) -> list[dict]:
    """Every row of one case (a worker's unit of work): ``job = (case, rows, faces, parts)``."""
    case, rows, faces, vertex_part = job
    with torch_threads(1):
        return [score(case, row, faces, vertex_part) for row in rows]
