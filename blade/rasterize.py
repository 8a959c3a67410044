"""Mesh silhouettes: an exact hard rasteriser (numpy) and a differentiable soft one (PyTorch, CPU).

Conventions: OpenCV camera (x right, y down, z forward), ``K`` in pixels, pixel centres at integer
coordinates (pixel ``(row, col)`` is the point ``(x=col, y=row)``); image points are ``(x, y)``
px.  Faces with a vertex closer than ``NEAR`` (m) are dropped (no clipping), which is exact for
our data: the camera is outside the body.  A pixel is covered when its centre lies inside or on
a projected triangle (scanline spans, vectorised over faces).

:func:`rasterize_faces` (z-buffered face ids), :func:`rasterize_mask` and
:func:`rasterize_parts` are the exact rasterisers for metrics and labels.
:class:`ContourRasterizer` is the soft silhouette for the camera solver: ``sigmoid(D / sigma)``
with ``D`` the signed distance to the silhouette outline, in a band around the outline only;
its 0.5-level set is the hard mask exactly.

Choice of soft rasteriser (``python -m benchmarks.bench_camera``: 6 posed Anny bodies, full
27.4k-face mesh, 256 x 256, Tz 0.4-6 m, default schedule of :mod:`blade.camera`; 2 shared CPU
cores at load ~1.5, one torch thread; the unhurried reference takes 3.4 s; multi-start
moment initialisation of :mod:`blade.camera`)::

    rasteriser              CPU s/image   IoU    gap to unhurried (mean/max)   E_f      E_Txy
    contour (this module)      0.56       99.84        0.03 / 0.17 pt          0.0003   0.3 mm
    vertex splatting           0.69       99.72        0.15 / 0.40 pt          0.0004   0.2 mm

Vertex splatting (Gaussian splats of projected vertices weighted by projected area; the
benchmark keeps it) is slower -- per-face bookkeeping dominates both -- and blurs thin parts,
missing the 1-point goal on one image; it is not kept here.  The first design, per-face soft
triangles ``sigmoid(d / sigma)`` over bounding boxes combined as ``1 - prod(1 - p)`` on a
decimated mesh, was dropped during development (toy body, 12.5k faces decimated by vertex clustering to 1.4k
and 3k): the product swells the silhouette wherever many faces meet the outline (its 0.5-level
set had IoU 63-95 with the exact mask at 64-256 px, worse at coarse levels where faces are
sub-pixel), and decimation alone lost 3-9 IoU points on thin limbs.  The contour rasteriser
needs no decimation: only outline edges get soft bands and gradients.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

NEAR = 1e-3  # m: faces with a vertex closer than this are dropped
_MAX_PAIRS = 2_000_000  # face-pixel pairs per chunk in the hard rasteriser


def project(points, K):
    """Pinhole projection ``(N, 3)`` camera points -> ``(N, 2)`` pixels; numpy or torch."""
    p = points @ K.T
    return p[:, :2] / p[:, 2:3]


def _corners(uv, corners):
    """Corner coordinates ``xs, ys`` (k, N) px of polygons with vertex indices corners (k, N).

    Everything below works on this row layout: its 1-D gathers and row-wise arithmetic are
    several times faster in numpy than the (N, k, 2) layout, provided the rows stay contiguous
    (subsets are taken with ``np.take`` / ``np.compress``, not ``xs[:, idx]``).
    """
    corners = np.ascontiguousarray(corners)
    return uv[:, 0][corners], uv[:, 1][corners]


def _face_tests(xs, ys, z, corners):
    """Per face (F,): twice the signed projected area (px^2), and whether its three vertices are
    in front of the ``NEAR`` plane.  xs, ys (3, F) px; z (V,) m; corners (3, F)."""
    front = z > NEAR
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


def _drawable(vertices_cam, faces, K):
    """Project and keep the faces in front of the camera with non-zero image area.

    Returns ``(v (V, 3), keep (F',) face indices, xs, ys (3, F') px)``.
    """
    v = np.asarray(vertices_cam, np.float64)
    corners = np.ascontiguousarray(np.asarray(faces, np.int64).T)
    xs, ys = _corners(project(v, np.asarray(K, np.float64)), corners)
    area2, visible = _face_tests(xs, ys, v[:, 2], corners)
    keep = np.flatnonzero(visible & (np.abs(area2) > 1e-12))
    return v, keep, np.take(xs, keep, axis=1), np.take(ys, keep, axis=1)


def rasterize_faces(vertices_cam, faces, K, H, W):
    """Exact z-buffered rasterisation.

    vertices_cam (V, 3) m, camera frame; faces (F, 3); K (3, 3) px.  A pixel is covered by a face
    when its centre lies inside or on the projected triangle; depth is interpolated
    perspective-correctly and the nearest face wins.
    Returns ``face_id`` (H, W) int64 (-1 = background) and ``bary`` (H, W, 3) float64, the
    screen-space barycentric weights of the winning face's vertices.
    """
    v, keep, xs, ys = _drawable(vertices_cam, faces, K)
    inv_z = 1.0 / v[np.asarray(faces, np.int64)[keep], 2]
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


def rasterize_mask(vertices_cam, faces, K, H, W):
    """Hard person mask (H, W) bool: pixels whose centre lies in a projected face in front of
    the camera (the coverage of :func:`rasterize_faces`, without the z-buffer)."""
    return _coverage(*_drawable(vertices_cam, faces, K)[2:], H, W).reshape(H, W)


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


def _segment_distance(p, seg):
    """Distance (px) from points p (N, 2) to segments seg (N, 2, 2), torch, differentiable."""
    e = seg[:, 1] - seg[:, 0]
    w = p - seg[:, 0]
    h = ((w * e).sum(-1) / (e * e).sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)
    return ((w - h[:, None] * e).pow(2).sum(-1) + 1e-12).sqrt()


def _unique_edges(faces):
    """Undirected edges (E, 2) of faces (F, 3), with ``inverse`` (3F,) mapping the half-edges
    ``[f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]`` to them."""
    half = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    n = half.max() + 1
    keys, inverse = np.unique(half[:, 0] * n + half[:, 1], return_inverse=True)
    return np.stack([keys // n, keys % n], axis=1), inverse


class ContourRasterizer:
    """Sparse soft silhouette of a mesh of fixed topology (see the module docstring).

    ``sil = sigmoid(D / sigma)`` with ``D`` the signed distance (px, > 0 inside) from each pixel
    centre to the silhouette outline, computed in a band of ``3 sigma`` around the outline edges
    and saturated (exactly 0 or 1) beyond.  Inside/outside is the hard coverage of the faces in
    front of the camera with positive projected area: for a closed mesh (as body models are)
    either orientation class covers the silhouette exactly, at half the cost of both; an open
    mesh shows its holes.  Outline edges are the contour edges (between a face with positive and
    one with non-positive projected area, or on the mesh boundary) whose outer side is not
    covered: a probe 1.5 px outwards from the edge midpoint must land on an uncovered pixel,
    which drops occluding contours inside the silhouette.  Everything but the distances of the
    nearest outline edge per pixel runs in numpy; gradients reach those edges' vertices only.
    """

    _PROBE = 1.5  # px
    _FAR = 1e4  # px: distance of pixels outside every band

    def __init__(self, faces, sigma=0.5):
        faces = np.asarray(faces, np.int64)
        self.faces, self.sigma = faces, sigma
        self.corners = np.ascontiguousarray(faces.T)  # (3, F): 1-D gathers are fast
        self.edges, inverse = _unique_edges(faces)
        opposite = np.concatenate([faces[:, 2], faces[:, 0], faces[:, 1]])
        face_of = np.tile(np.arange(len(faces)), 3)
        order = np.argsort(inverse, kind="stable")
        counts = np.bincount(inverse)
        first, last = order[np.cumsum(counts) - counts], order[np.cumsum(counts) - 1]
        self.edge_faces = np.stack([face_of[first], face_of[last]], axis=1)  # equal on a boundary
        self.edge_inner = np.stack([opposite[first], opposite[last]], axis=1)

    def __call__(self, vertices_cam, K, H, W):
        """vertices_cam (V, 3) m and K (3, 3) px, torch (differentiable).

        Returns ``(sil (H, W) torch in [0, 1], covered (H, W) bool numpy)``.
        """
        with torch.no_grad():
            uv = project(vertices_cam, K).numpy()
        xs, ys = _corners(uv, self.corners)
        area2, visible = _face_tests(xs, ys, vertices_cam[:, 2].detach().numpy(), self.corners)
        positive = area2 > 1e-12
        drawn = visible & positive
        covered = _coverage(np.compress(drawn, xs, axis=1), np.compress(drawn, ys, axis=1), H, W)
        outline = self.edges[self._outline(uv, positive, visible, covered, H, W)]
        pix, p, ends = self._nearest_edges(uv, outline, H, W)
        seg = project(vertices_cam[torch.from_numpy(ends.reshape(-1))], K).view(-1, 2, 2)
        d = _segment_distance(torch.from_numpy(p).to(seg.dtype), seg)
        D = torch.full((H * W,), self._FAR, dtype=seg.dtype).index_put((torch.from_numpy(pix),), d)
        sil = torch.sigmoid(torch.where(torch.from_numpy(covered), D, -D) / self.sigma)
        return sil.view(H, W), covered.reshape(H, W)

    def _nearest_edges(self, uv, outline, H, W):
        """For each pixel within ``3 sigma`` of an outline edge (E, 2): its flat index (N,), centre
        (N, 2) px and the vertex ids (N, 2) of the nearest edge (ties: any one)."""
        e, x, y = _box_pixels(*_pixel_boxes(*_corners(uv, outline.T), H, W, 3.0 * self.sigma))
        pix, p = y * W + x, np.stack([x, y], axis=1).astype(np.float64)
        dist = _segment_distance(torch.from_numpy(p), torch.from_numpy(uv[outline[e]])).numpy()
        dmin = torch.full((H * W,), self._FAR, dtype=torch.float64)
        dmin = dmin.scatter_reduce(0, torch.from_numpy(pix), torch.from_numpy(dist), "amin").numpy()
        win = np.flatnonzero(dist <= dmin[pix])
        win = win[np.unique(pix[win], return_index=True)[1]]
        return pix[win], p[win], outline[e[win]]

    def _outline(self, uv, positive, visible, covered, H, W):
        """Indices of the outline edges (see the class docstring)."""
        f0, f1 = self.edge_faces.T
        k0, k1 = positive[f0] & visible[f0], positive[f1] & visible[f1]
        boundary = (f0 == f1) & visible[f0]
        sel = np.flatnonzero((k0 != k1) | boundary)
        a, b = uv[self.edges[sel, 0]], uv[self.edges[sel, 1]]
        inner = uv[np.where(k0[sel] | boundary[sel], self.edge_inner[sel, 0], self.edge_inner[sel, 1])]
        n = np.stack([b[:, 1] - a[:, 1], a[:, 0] - b[:, 0]], axis=1)
        n *= -np.sign(((inner - a) * n).sum(axis=1, keepdims=True))
        n /= np.linalg.norm(n, axis=1, keepdims=True).clip(1e-12)
        probe = np.rint(0.5 * (a + b) + self._PROBE * n).astype(np.int64)
        inside = (probe[:, 0] >= 0) & (probe[:, 0] < W) & (probe[:, 1] >= 0) & (probe[:, 1] < H)
        hit = np.zeros(len(sel), bool)
        hit[inside] = covered[probe[inside, 1] * W + probe[inside, 0]]
        return sel[~hit]


def gaussian_blur(image, sigma):
    """Separable Gaussian blur (std ``sigma`` px, radius 3 sigma, zero outside) of (H, W) torch."""
    if sigma <= 0:
        return image
    r = max(1, int(np.ceil(3.0 * sigma)))
    k = torch.exp(-0.5 * (torch.arange(-r, r + 1, dtype=image.dtype) / sigma) ** 2)
    k = k / k.sum()
    x = image[None, None]
    x = F.conv2d(x, k.view(1, 1, 1, -1), padding=(0, r))
    x = F.conv2d(x, k.view(1, 1, -1, 1), padding=(r, 0))
    return x[0, 0]
