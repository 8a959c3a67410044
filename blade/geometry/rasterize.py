"""Differentiable mesh silhouettes for the camera solver (PyTorch, CPU), on top of the exact
rasteriser of :mod:`bedlamcc.raster` (re-exported here: ``rasterize_faces``, ``rasterize_mask``,
``rasterize_parts``, ``project``, ``NEAR``).

Conventions: those of :mod:`bedlamcc.raster` (OpenCV camera, ``K`` in pixels, pixel centres at
integer coordinates).
:class:`ContourRasterizer` is the soft silhouette for the camera solver: ``sigmoid(D / sigma)``
with ``D`` the signed distance to the silhouette outline, in a band around the outline only;
its 0.5-level set is the hard mask exactly.

Choice of soft rasteriser (``python -m benchmarks.bench_camera``: 6 posed Anny bodies, full
27.4k-face mesh, 256 x 256, Tz 0.4-6 m, default schedule of :mod:`blade.camera.solver`; 2 shared CPU
cores at load ~1.5, one torch thread; the unhurried reference takes 3.4 s; multi-start
moment initialisation of :mod:`blade.camera.solver`)::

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

from bedlamcc.raster import (  # noqa: E402,F401  (re-exported: the exact rasteriser)
    NEAR,
    _box_pixels,
    _corners,
    _coverage,
    _face_tests,
    _pixel_boxes,
    project,
    rasterize_faces,
    rasterize_mask,
    rasterize_parts,
)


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
        area2, visible = _face_tests(xs, ys, vertices_cam[:, 2].detach().numpy() > NEAR, self.corners)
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


def blur_silhouette_zero_padded(image, sigma):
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
