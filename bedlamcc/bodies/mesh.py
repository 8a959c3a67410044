"""Mesh utilities for posed bodies: camera clearance, decimation and export (numpy/trimesh).

All positions in metres, in whatever frame the inputs share (the world, for ``BodyMesh``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bedlamcc.bodies.base import BodyMesh


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from point ``p`` (3,) to segments [a, b], each (F, 3)."""
    ab = b - a
    t = np.clip(_dot(p - a, ab) / np.maximum(_dot(ab, ab), 1e-30), 0.0, 1.0)
    return np.linalg.norm(a + ab * t[:, None] - p, axis=-1)


def point_triangle_distances(point: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unsigned distances from ``point`` (3,) to each of ``triangles`` (F, 3, 3)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    normal = np.cross(b - a, c - a)
    area2 = np.linalg.norm(normal, axis=-1)
    inside = area2 > 1e-20
    for p0, p1 in ((a, b), (b, c), (c, a)):
        inside &= _dot(np.cross(p1 - p0, point - p0), normal) >= 0.0
    plane = np.abs(_dot(point - a, normal)) / np.maximum(area2, 1e-20)
    edges = np.minimum.reduce([_point_segment_distances(point, p0, p1)
                               for p0, p1 in ((a, b), (b, c), (c, a))])
    return np.where(inside, plane, edges)


def winding_number(point: np.ndarray, triangles: np.ndarray) -> float:
    """Generalised winding number of ``triangles`` (F, 3, 3) around ``point`` (3,): ~±1 inside
    a closed surface, ~0 outside, and robust to small holes and open seams."""
    a, b, c = (triangles[:, k] - point for k in range(3))
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    numerator = _dot(a, np.cross(b, c))
    denominator = la * lb * lc + _dot(a, b) * lc + _dot(b, c) * la + _dot(c, a) * lb
    return float(np.sum(2.0 * np.arctan2(numerator, denominator)) / (4.0 * np.pi))


def camera_clearance(mesh: BodyMesh, faces: np.ndarray, camera_position) -> float:
    """Signed distance (metres) from ``camera_position`` to the body surface: positive
    outside, negative inside (inside = |winding number| > 0.5). Cameras with a clearance
    under 0.05 m are to be rejected. Exact: only triangles that can hold the nearest point
    (a vertex within the nearest vertex distance plus the longest edge) are measured."""
    point = np.asarray(camera_position, np.float64).reshape(3)
    vertices = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(faces)
    triangles = vertices[faces]
    vertex_distance = np.linalg.norm(vertices - point, axis=1)
    longest_edge = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=-1).max()
    near = vertex_distance[faces].min(1) <= vertex_distance.min() + longest_edge
    distance = float(point_triangle_distances(point, triangles[near]).min())
    return -distance if abs(winding_number(point, triangles)) > 0.5 else distance


def _cluster(vertices: np.ndarray, faces: np.ndarray, cell: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering step: cluster id per vertex on a grid of ``cell`` metres, and the
    faces between three distinct clusters (duplicates removed, winding kept)."""
    keys = np.floor((vertices - vertices.min(0)) / cell).astype(np.int64)
    _, cluster = np.unique(keys, axis=0, return_inverse=True)
    cluster = cluster.reshape(-1)
    f = cluster[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return cluster, f[np.sort(first)]


def _representatives(vertices: np.ndarray, cluster: np.ndarray) -> np.ndarray:
    """For each cluster id, the index of its vertex nearest the cluster's centroid."""
    count = np.bincount(cluster)
    centroid = np.stack([np.bincount(cluster, vertices[:, k]) for k in range(3)], 1) / count[:, None]
    distance = np.linalg.norm(vertices - centroid[cluster], axis=1)
    order = np.lexsort((distance, cluster))
    return order[np.searchsorted(cluster[order], np.arange(len(count)))]


def decimate(vertices: np.ndarray, faces: np.ndarray, target_faces: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertex-clustering decimation to at most ``target_faces`` triangles (as close as a
    bisection on the grid size gets). Returns (vertices (K, 3), faces (F', 3) int32,
    vertex_index (K,)): each kept vertex is an original one, ``vertices[vertex_index]``, so
    ``vertex_part[vertex_index]`` gives its part and ``posed[vertex_index]`` decimates any
    other pose of the same topology. Decimate a rest-pose mesh: clustering merges surfaces
    closer than the grid size (touching limbs)."""
    vertices = np.asarray(vertices, np.float64)
    faces = np.asarray(faces)
    if len(faces) <= target_faces:
        return vertices.astype(np.float32), faces.astype(np.int32), np.arange(len(vertices))
    low, high = 1e-6, float(np.ptp(vertices, axis=0).max())
    best = _cluster(vertices, faces, high)
    for _ in range(30):
        cell = np.sqrt(low * high)
        cluster, f = _cluster(vertices, faces, cell)
        if len(f) <= target_faces:
            high, best = cell, (cluster, f)
        else:
            low = cell
    cluster, f = best
    used, f = np.unique(f, return_inverse=True)
    vertex_index = _representatives(vertices, cluster)[used]
    return vertices[vertex_index].astype(np.float32), f.reshape(-1, 3).astype(np.int32), vertex_index


def export_mesh(path: str | Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """Write a triangle mesh as PLY or OBJ (chosen by the suffix); returns the path."""
    import trimesh

    path = Path(path)
    if path.suffix.lower() not in (".ply", ".obj"):
        raise ValueError(f"export_mesh writes .ply or .obj, got {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.Trimesh(vertices=np.asarray(vertices), faces=np.asarray(faces), process=False).export(path)
    return path
