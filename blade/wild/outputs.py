"""What ``blade predict`` writes per photo (``NAME.json``, ``NAME.ply``, ``NAME_overlay.png``)
and once per run (``contact_sheet.png``, ``summary.json``)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from bedlamcc.atomic import atomic_write_bytes
from bedlamcc.raster import rasterize_mask
from bedlamcc.shade import blend_over, shade_mesh
from bedlamcc.skeleton import JOINT_PARENTS


def write_prediction(prediction, photo, out: Path) -> list[Path]:
    """The three files of one photo; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    base = out / prediction.name
    paths = [base.with_suffix(".json"), base.with_suffix(".ply"), out / f"{prediction.name}_overlay.png"]
    atomic_write_bytes(paths[0], (json.dumps(prediction.to_json(), indent=1) + "\n").encode())
    write_mesh(paths[1], prediction.vertices_cam, prediction.faces)
    figure = overlay_figure(photo.original, prediction)
    figure.savefig(paths[2], dpi=100)
    figure.clear()
    return paths


def write_mesh(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """The mesh in camera coordinates (metres, OpenCV axes) as PLY, via trimesh."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces), process=False)
    atomic_write_bytes(path, mesh.export(file_type="ply"))


def draw_prediction(ax, rgb: np.ndarray, prediction, title: str | None = None) -> None:
    """The photo, the person mask's outline (white), the solved mesh silhouette (green) and
    the skeleton (yellow) drawn with the solved camera."""
    height, width = rgb.shape[:2]
    silhouette = rasterize_mask(prediction.vertices_cam, prediction.faces, prediction.K, height, width)
    ax.imshow(rgb)
    ax.contour(prediction.mask, levels=[0.5], colors="white", linewidths=0.8, linestyles="dashed")
    ax.contour(silhouette, levels=[0.5], colors="#00ff66", linewidths=1.0)
    uv, in_front = prediction.joints_2d, prediction.joints_cam[:, 2] > 0.01
    for child, parent in enumerate(JOINT_PARENTS):
        if parent >= 0 and in_front[child] and in_front[parent]:
            ax.plot(*uv[[parent, child]].T, color="#ffcc00", linewidth=1.0)
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)
    ax.set_title(title or (f"{prediction.name}: Tz {prediction.tz:.2f} m, f {prediction.f_px:.0f} px, "
                           f"IoU {prediction.mask_iou_percent:.1f} %"), fontsize=8)
    ax.axis("off")


def draw_side_view(ax, prediction) -> None:
    """The mesh and skeleton seen from the side (camera x axis towards the viewer): depth z
    across (m, the camera at 0 looking right), height -y up, the field of view's edges; shows
    the camera distance and a mesh through or behind the camera, which the front view hides."""
    vertices, joints = np.asarray(prediction.vertices_cam), np.asarray(prediction.joints_cam)
    ax.scatter(vertices[:, 2], -vertices[:, 1], s=0.2, c="#00aa55", alpha=0.3, linewidths=0)
    for child, parent in enumerate(JOINT_PARENTS):
        if parent >= 0:
            ax.plot(joints[[parent, child], 2], -joints[[parent, child], 1], color="#cc8800", linewidth=1.0)
    far = max(float(vertices[:, 2].max()) * 1.15, 0.1)
    half_height = prediction.image_size[1] / (2 * float(prediction.K[1, 1]))
    for sign in (-1, 1):  # the vertical field of view's edges (y = +-z H / 2f)
        ax.plot([0, far], [0, sign * far * half_height], color="grey", linewidth=0.8, linestyle="dotted")
    ax.plot([0], [0], marker=">", color="black", markersize=8)
    ax.axvline(0, color="red", linewidth=0.6, alpha=0.6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("depth z (m)", fontsize=7)
    ax.set_ylabel("up, -y (m)", fontsize=7)
    ax.set_title(f"side view: Tz {prediction.tz:.2f} m", fontsize=8)
    ax.tick_params(labelsize=6)


def draw_shaded(ax, rgb: np.ndarray, prediction, title: str | None = None) -> None:
    """The solved mesh shaded (:func:`bedlamcc.shade.shade_mesh`) over the photo with the solved
    camera, and the person mask's outline (white, dashed): where the body and limbs lie."""
    height, width = rgb.shape[:2]
    shaded, covered = shade_mesh(prediction.vertices_cam, prediction.faces, prediction.K, height, width)
    ax.imshow(blend_over(rgb, shaded, covered))
    ax.contour(prediction.mask, levels=[0.5], colors="white", linewidths=0.8, linestyles="dashed")
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)
    ax.set_title(title or f"{prediction.name}: mesh, f {prediction.f_px:.0f} px", fontsize=8)
    ax.axis("off")


def overlay_figure(rgb: np.ndarray, prediction):
    """Three panels: the photo with the fit's outlines and skeleton (:func:`draw_prediction`),
    the shaded mesh over the photo (:func:`draw_shaded`) and the side view."""
    from matplotlib.figure import Figure

    height, width = rgb.shape[:2]
    fig = Figure(figsize=(13, 6 * height / width))
    draw_prediction(fig.add_axes([0, 0, 0.4, 0.94]), rgb, prediction)
    draw_shaded(fig.add_axes([0.41, 0, 0.4, 0.94]), rgb, prediction, title="shaded mesh")
    draw_side_view(fig.add_axes([0.84, 0.1, 0.15, 0.8]), prediction)
    return fig


def contact_sheet(items: list[tuple[np.ndarray, object]], path: Path) -> Path:
    """Every photo of the run with its shaded mesh (:func:`draw_shaded`) and side view, in a
    grid."""
    from matplotlib.figure import Figure

    cols = math.ceil(math.sqrt(len(items)))
    rows = math.ceil(len(items) / cols)
    fig = Figure(figsize=(5.0 * cols, 3.4 * rows))
    axes = fig.subplots(rows, 2 * cols, squeeze=False, gridspec_kw={"width_ratios": [3, 2] * cols})
    for ax in axes.flat:
        ax.axis("off")
    for i, (rgb, prediction) in enumerate(items):
        front, side = axes[i // cols, 2 * (i % cols)], axes[i // cols, 2 * (i % cols) + 1]
        draw_shaded(front, rgb, prediction, title=f"{prediction.name}: Tz {prediction.tz:.2f} m, "
                    f"f {prediction.f_px:.0f} px, IoU {prediction.mask_iou_percent:.1f} %")
        side.axis("on")
        draw_side_view(side, prediction)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    fig.clear()
    return path
