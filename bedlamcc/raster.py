"""The exact mesh rasteriser (numpy): person masks, z-buffered face ids and body-part maps.

Conventions: OpenCV camera (x right, y down, z forward), ``K`` in pixels, pixel centres at integer
coordinates (pixel ``(row, col)`` is the point ``(x=col, y=row)``); image points are ``(x, y)``
px.  Faces with a vertex closer than ``NEAR`` (m) are dropped (no clipping), which is exact for
our data: the camera is outside the body.  A pixel is covered when its centre lies inside or on
a projected triangle (scanline spans, vectorised over faces).

Used by the generator's checks (``bedlamcc verify``, ``preview``) and by the trainer's metrics
and camera solver (``blade.geometry.rasterize`` adds the differentiable soft silhouette on top).
"""

from __future__ import annotations

import numpy as np

from bedlamcc.lens import NEAR  # noqa: F401  (NEAR, project: re-exported)
from bedlamcc.lens import pinhole_project as project
from bedlamcc.lens import project as lens_project

_MAX_PAIRS = 2_000_000  # face-pixel pairs per chunk in the hard rasteriser


def _corners(uv, corners):
    """Corner coordinates ``xs, ys`` (k, N) px of polygons with vertex indices corners (k, N).

    Everything below works on this row layout: its 1-D gathers and row-wise arithmetic are
    several times faster in numpy than the (N, k, 2) layout, provided the rows stay contiguous
    (subsets are taken with ``np.take`` / ``np.compress``, not ``xs[:, idx]``).
    """
    corners = np.ascontiguousarray(corners)
    return uv[:, 0][corners], uv[:, 1][corners]


def _face_tests(xs, ys, front, corners):
    """Per face (F,): twice the signed projected area (px^2), and whether its three vertices are
    valid (in front of the ``NEAR`` plane; inside a fisheye's field).  xs, ys (3, F) px; front
    (V,) bool, each vertex's validity; corners (3, F)."""
    area2 = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0])
    return area2, front[corners[0]] & front[corners[1]] & front[corners[2]]


def _pixel_boxes(xs, ys, H, W, margin):
    """Inclusive pixel-centre bounding boxes ``x_lo, y_lo, x_hi, y_hi`` (N,) int64 of polygons
    with corners xs, ys (k, N) px, grown by ``margin`` px and clipped to the image (empty where
    ``hi < lo``)."""
    x_lo = np.maximum(np.ceil(xs.min(axis=0) - margin), 0).astype(np.int64)
    y_lo = np.maximum(np.ceil(ys.min(axis=0) - margin), 0).astype(np.int64)
    x_hi = np.minimum(np.floor(xs.max(axis=0) + margin), W - 1).astype(np.int64)
    y_hi = np.minimum(np.floor(ys.max(axis=0) + margin), H - 1).astype(np.int64)
    return x_lo, y_lo, x_hi, y_hi


def _box_pixels(x_lo, y_lo, x_hi, y_hi):
    """Enumerate the pixels of inclusive boxes (N,): returns ``box, x, y`` (M,) int64."""
    w, h = np.maximum(x_hi - x_lo + 1, 0), np.maximum(y_hi - y_lo + 1, 0)
    n = w * h
    box = np.repeat(np.arange(len(n)), n)
    local = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    return box, x_lo[box] + local % w[box], y_lo[box] + local // w[box]


def _edge_functions(xs, ys):
    """Barycentric weights as linear functions ``w_k = A_k x + B_k y + C_k``: A, B, C (3, F)."""
    xi, yi, xj, yj = xs[[1, 2, 0]], ys[[1, 2, 0]], xs[[2, 0, 1]], ys[[2, 0, 1]]
    area2 = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0])
    A, B = (yi - yj) / area2, (xj - xi) / area2
    return A, B, -(A * xi + B * yi)


def _row_spans(xs, ys, H, W):
    """Scanline spans of the pixel centres inside or on each triangle.

    xs, ys (3, F) px, non-degenerate triangles.  Returns ``face, y, x0, x1`` (N,) int64: on row
    ``y`` face ``face`` covers pixel centres ``x0..x1`` (inclusive, non-empty, inside the image).
    On a row, ``w_k = A_k x + r_k >= 0`` bounds x from below where ``A_k > 0``, from above where
    ``A_k < 0``, and is a yes/no test where ``A_k = 0``.
    """
    x_lo, y_lo, x_hi, y_hi = _pixel_boxes(xs, ys, H, W, 0.0)
    rows = np.where(x_hi >= x_lo, np.maximum(y_hi - y_lo + 1, 0), 0)
    some = np.flatnonzero(rows)
    rows = rows[some]
    i = np.repeat(np.arange(len(some)), rows)
    y = y_lo[some][i] + np.arange(rows.sum()) - np.repeat(np.cumsum(rows) - rows, rows)
    A, B, C = _edge_functions(np.take(xs, some, axis=1), np.take(ys, some, axis=1))
    left, right = x_lo[some][i].astype(np.float64), x_hi[some][i].astype(np.float64)
    ok = np.ones(len(i), bool)
    for k in range(3):
        a, r = A[k][i], B[k][i] * y + C[k][i]
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -r / a
        left = np.where(a > 0, np.maximum(left, np.ceil(bound - 1e-9)), left)
        right = np.where(a < 0, np.minimum(right, np.floor(bound + 1e-9)), right)
        ok &= (a != 0) | (r >= -1e-12)
    ok &= right >= left
    return some[i[ok]], y[ok], left[ok].astype(np.int64), right[ok].astype(np.int64)


def _coverage(xs, ys, H, W):
    """Pixels (H * W,) bool whose centre lies in any triangle xs, ys (3, F), non-degenerate."""
    _, y, x0, x1 = _row_spans(xs, ys, H, W)
    row = y * (W + 1)
    steps = np.bincount(row + x0, minlength=H * (W + 1)) - np.bincount(row + x1 + 1, minlength=H * (W + 1))
    return (np.cumsum(steps.reshape(H, W + 1), axis=1)[:, :W] > 0).reshape(-1)


def _covered_pixels(xs, ys, H, W):
    """Yield, in chunks of at most ``_MAX_PAIRS``, the (face, pixel) pairs of covered pixels.

    xs, ys (3, F) px, non-degenerate triangles.  Yields ``face (N,)``, ``pixel (N,) = y W + x``
    and the barycentric weights ``bary (N, 3)`` of the pixel centres.
    """
    face, y, x0, x1 = _row_spans(xs, ys, H, W)
    A, B, C = _edge_functions(xs, ys)
    cost = np.cumsum(x1 - x0 + 1)
    bounds = np.searchsorted(cost, np.arange(_MAX_PAIRS, cost[-1] if len(cost) else 0, _MAX_PAIRS))
    for chunk in np.split(np.arange(len(face)), bounds):
        span, x, _ = _box_pixels(x0[chunk], y[chunk], x1[chunk], y[chunk])
        f, yy = face[chunk][span], y[chunk][span]
        a, b, c = (np.take(coef, f, axis=1) for coef in (A, B, C))
        yield f, yy * W + x, (a * x + b * yy + c).T


def _drawable(vertices_cam, faces, K, lens=None, size=None):
    """Project and keep the faces in front of the camera with non-zero image area.

    Under another ``lens`` than the pinhole (bedlamcc.lens; ``size`` = (W, H)) the vertices are
    projected with it and a face is kept when its three vertices are valid for it (inside a
    fisheye's field, in front of a distorted pinhole); its edges are drawn straight between them (on a body mesh a face spans a few pixels, where the lens's
    curvature is far below one). Returns ``(v (V, 3), keep (F',) face indices, xs, ys (3, F')
    px)``.
    """
    v = np.asarray(vertices_cam, np.float64)
    corners = np.ascontiguousarray(np.asarray(faces, np.int64).T)
    if lens is None or lens.is_pinhole:
        xs, ys = _corners(project(v, np.asarray(K, np.float64)), corners)
        valid = v[:, 2] > NEAR
    else:
        uv, valid = lens_project(v, lens, K, size)
        xs, ys = _corners(uv, corners)
    area2, visible = _face_tests(xs, ys, valid, corners)
    keep = np.flatnonzero(visible & (np.abs(area2) > 1e-12))
    return v, keep, np.take(xs, keep, axis=1), np.take(ys, keep, axis=1)


def rasterize_faces(vertices_cam, faces, K, H, W, lens=None):
    """Exact z-buffered rasterisation.

    vertices_cam (V, 3) m, camera frame; faces (F, 3); K (3, 3) px; ``lens`` a fisheye
    (bedlamcc.lens) or None (the pinhole).  A pixel is covered by a face when its centre lies
    inside or on the projected triangle; depth is interpolated perspective-correctly (under a
    fisheye: the inverse distance along the ray, interpolated linearly) and the nearest face
    wins.  Returns ``face_id`` (H, W) int64 (-1 = background) and ``bary`` (H, W, 3) float64,
    the screen-space barycentric weights of the winning face's vertices.
    """
    v, keep, xs, ys = _drawable(vertices_cam, faces, K, lens, (W, H))
    corner_points = v[np.asarray(faces, np.int64)[keep]]
    inv_z = 1.0 / (np.linalg.norm(corner_points, axis=-1) if lens is not None and lens.is_fisheye
                   else corner_points[..., 2])
    best = np.full(H * W, -np.inf)
    face_id = np.full(H * W, -1, np.int64)
    bary = np.zeros((H * W, 3))
    for f, pix, w in _covered_pixels(xs, ys, H, W):
        iz = (w * inv_z[f]).sum(axis=1)
        order = np.lexsort((-iz, pix))
        first = np.ones(len(order), bool)
        first[1:] = pix[order][1:] != pix[order][:-1]
        win = order[first]
        win = win[iz[win] > best[pix[win]]]
        best[pix[win]] = iz[win]
        face_id[pix[win]] = keep[f[win]]
        bary[pix[win]] = w[win]
    return face_id.reshape(H, W), bary.reshape(H, W, 3)


def rasterize_mask(vertices_cam, faces, K, H, W, lens=None):
    """Hard person mask (H, W) bool: pixels whose centre lies in a projected face in front of
    the camera (the coverage of :func:`rasterize_faces`, without the z-buffer)."""
    return _coverage(*_drawable(vertices_cam, faces, K, lens, (W, H))[2:], H, W).reshape(H, W)


def rasterize_parts(vertices_cam, faces, K, H, W, vertex_part):
    """Body-part map (H, W) uint8: 0 background, ``part + 1`` on the body (z-buffered).

    A pixel takes the part of the winning face's vertex with the largest barycentric weight
    (the nearest vertex), so part borders follow the mesh at pixel precision.
    """
    face_id, bary = rasterize_faces(vertices_cam, faces, K, H, W)
    faces = np.asarray(faces, np.int64)
    on = face_id >= 0
    nearest = faces[face_id[on], bary[on].argmax(axis=1)]
    parts = np.zeros((H, W), np.uint8)
    parts[on] = np.asarray(vertex_part, np.uint8)[nearest] + 1
    return parts
