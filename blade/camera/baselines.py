"""Heuristic cameras of prior work, on the same inputs as :func:`blade.camera.solver.solve_camera`.

Those methods regress a weak-perspective camera ``(s, tx, ty)`` for a person crop (bbox centre
``(bx, by)``, side ``b`` px; crop coordinates normalised to [-1, 1]: ``u_crop = s (X + t)``).
Here the regressor is replaced by its ideal value fitted to the person mask, so the baselines
differ from the solver only in how they turn it into a full-image camera:

- orthographic fit: the mesh's x/y extent (m) against the mask bbox (px) gives the image scale
  ``k = sqrt(bbox_w bbox_h / (mesh_w mesh_h))`` px/m (``= s b / 2``), and bbox centre minus
  ``k`` times the mesh's extent centre gives the pelvis pixel ``p``;
- full-image translation (CLIFF's crop-to-full conversion, which the others share once their
  crop translation is expressed in the full image): ``Txy = (p - c) / k`` with ``c`` the
  principal point, and ``f / Tz = k``.

The three heuristics fix one of ``f`` and ``Tz``:

- :func:`constant_focal_camera` -- SMPLer-X / TokenHMR / AiOS: ``f = 5000`` px, so
  ``Tz = f / k = 2 f / (s b)`` (near-orthographic, far away).
- :func:`zolly_camera` -- Zolly: ``Tz`` given (its own depth estimate; here the same ``tz`` the
  solver gets) and ``f = s b Tz / 2 = k Tz``, with ``s`` the weak-perspective scale and ``b``
  the crop size in px.
- :func:`cliff_camera` -- CLIFF: ``f = sqrt(W^2 + H^2)`` px (the image diagonal) and
  ``Tz = 2 f / (s b) = f / k``.
"""

from __future__ import annotations

import math

import numpy as np

from blade.camera.solver import image_centre, solution_for


def weak_perspective_fit(vertices_rel, mask):
    """Orthographic fit of the mesh to the mask bbox.

    vertices_rel (V, 3) m, camera orientation, pelvis at the origin; mask (H, W) bool.  Returns
    ``(k, p)``: image scale ``k`` (px/m) and the pelvis pixel ``p`` (2,) (pixel centres at
    integers; the bbox spans from ``min - 0.5`` to ``max + 0.5``).
    """
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        raise ValueError("empty person mask")
    box_lo, box_hi = np.array([xs.min(), ys.min()]) - 0.5, np.array([xs.max(), ys.max()]) + 0.5
    V = np.asarray(vertices_rel, np.float64)[:, :2]
    mesh_lo, mesh_hi = V.min(axis=0), V.max(axis=0)
    k = math.sqrt(np.prod(box_hi - box_lo) / np.prod(mesh_hi - mesh_lo))
    return k, 0.5 * (box_lo + box_hi) - k * 0.5 * (mesh_lo + mesh_hi)


def weak_perspective_camera(vertices_rel, faces, mask, *, f_px=None, tz=None, K_init=None):
    """Full-image camera from :func:`weak_perspective_fit` with ``f`` or ``Tz`` fixed (exactly one).

    The principal point is ``K_init``'s or the image centre.  Returns a ``CameraSolution``.
    """
    if (f_px is None) == (tz is None):
        raise ValueError("give exactly one of f_px and tz")
    mask = np.asarray(mask, bool)
    c = image_centre(*mask.shape) if K_init is None else np.asarray(K_init, np.float64)[:2, 2]
    k, p = weak_perspective_fit(vertices_rel, mask)
    f_px = k * tz if f_px is None else f_px
    tz = f_px / k if tz is None else tz
    txy = (p - c) / k
    return solution_for(vertices_rel, faces, mask, f_px, [txy[0], txy[1], tz], c)


def constant_focal_camera(vertices_rel, faces, mask, tz=None, *, f_px=5000.0, K_init=None):
    """SMPLer-X / TokenHMR / AiOS style: constant ``f = 5000`` px; ``tz`` is ignored."""
    return weak_perspective_camera(vertices_rel, faces, mask, f_px=f_px, K_init=K_init)


def zolly_camera(vertices_rel, faces, mask, tz, *, K_init=None):
    """Zolly: ``f = s b Tz / 2`` from the weak-perspective scale at the given depth ``tz`` (m)."""
    return weak_perspective_camera(vertices_rel, faces, mask, tz=tz, K_init=K_init)


def cliff_focal(width: int, height: int) -> float:
    """CLIFF's focal length for an image of unknown lens: the diagonal ``sqrt(W^2 + H^2)`` px
    (a 53-degree diagonal field of view, about a 43 mm lens on full frame)."""
    return float(math.hypot(width, height))


def cliff_camera(vertices_rel, faces, mask, tz=None, *, K_init=None):
    """CLIFF: ``f = sqrt(W^2 + H^2)`` px and its crop-to-full translation; ``tz`` is ignored."""
    H, W = np.shape(mask)
    return weak_perspective_camera(vertices_rel, faces, mask, f_px=cliff_focal(W, H), K_init=K_init)
