"""A shaded picture of a mesh seen by a pinhole camera, for overlays (``blade predict``'s
``NAME_overlay.png``, the contact sheet).

It is the exact rasteriser's z-buffer (:func:`bedlamcc.raster.rasterize_faces`: the pixels and
faces the person mask uses) with smooth vertex normals (trimesh's, area-weighted) interpolated
per pixel and a Lambert light plus an ambient term: 0.18 s for Anny's 27k faces at 512², where
Blender's Workbench engine (the alternative at hand, bpy being a dependency) took 2.2 s for its
first render of the same mesh on the same 2 cores, bpy's import and scene set-up aside.
Conventions: OpenCV camera (x right, y
down, z forward), vertices in metres, ``K`` in pixels; colours linear in [0, 1].
"""
from __future__ import annotations

import numpy as np

from bedlamcc.raster import rasterize_faces

MESH_COLOUR = (0.65, 0.74, 0.86)
"""The mesh's albedo (a light blue, as HMR-style demos show bodies)."""

LIGHT_DIRECTION = (-0.3, -0.5, -1.0)
"""Towards the light, camera frame: from the camera, a little up (-y) and to the left (-x)."""

AMBIENT = 0.25
"""The share of the albedo that faces turned away from the light still show."""


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals (V, 3), area-weighted over the incident faces (trimesh), pointing
    out of a mesh whose faces wind counter-clockwise seen from outside."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False)
    return np.asarray(mesh.vertex_normals, np.float64)


def shade_mesh(vertices_cam, faces, K, height: int, width: int,
               colour=MESH_COLOUR) -> tuple[np.ndarray, np.ndarray]:
    """The mesh shaded from the camera: ``rgb`` (H, W, 3) float in [0, 1] (0 off the mesh) and
    ``covered`` (H, W) bool, the pixels the mesh covers (the same as the hard person mask of
    :func:`bedlamcc.raster.rasterize_mask`).

    Per covered pixel the winning face's vertex normals are mixed by the pixel's barycentric
    weights; a normal facing away from the camera (a back face seen through a hole) is flipped,
    so both sides of a surface light alike.
    """
    faces = np.asarray(faces, np.int64)
    face_id, bary = rasterize_faces(vertices_cam, faces, K, height, width)
    covered = face_id >= 0
    normals = vertex_normals(vertices_cam, faces)
    n = np.einsum("pk,pkc->pc", bary[covered], normals[faces[face_id[covered]]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rays = _pixel_rays(K, height, width)[covered]
    n = np.where((n * rays).sum(axis=1, keepdims=True) > 0, -n, n)
    light = np.asarray(LIGHT_DIRECTION, np.float64) / np.linalg.norm(LIGHT_DIRECTION)
    lambert = np.clip(n @ light, 0.0, 1.0)
    rgb = np.zeros((height, width, 3))
    rgb[covered] = np.asarray(colour)[None] * (AMBIENT + (1 - AMBIENT) * lambert)[:, None]
    return rgb, covered


def _pixel_rays(K, height: int, width: int) -> np.ndarray:
    """Viewing direction (H, W, 3) through every pixel centre (not normalised; z = 1)."""
    K = np.asarray(K, np.float64)
    x, y = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    return np.stack([(x - K[0, 2]) / K[0, 0], (y - K[1, 2]) / K[1, 1], np.ones_like(x)], axis=-1)


def blend_over(photo: np.ndarray, rgb: np.ndarray, covered: np.ndarray, opacity: float = 0.8) -> np.ndarray:
    """The shaded mesh laid over ``photo`` (H, W, 3; uint8 or float in [0, 1]) with ``opacity``
    where it covers; returns float (H, W, 3) in [0, 1]."""
    photo = np.asarray(photo)
    base = photo[..., :3].astype(np.float64) / (255.0 if photo.dtype.kind in "ui" else 1.0)
    out = base.copy()
    out[covered] = (1 - opacity) * base[covered] + opacity * rgb[covered]
    return out
