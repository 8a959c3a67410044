"""Camera lens models: how a point in camera coordinates lands on the image.

Conventions: OpenCV camera (x right, y down, z forward), metres; pixels with centres on integer
coordinates, principal point ``(cx, cy)`` at the image centre ``((W - 1) / 2, (H - 1) / 2)``.
A point's ray makes the angle ``theta`` with the optical axis (+z) and the azimuth ``phi =
atan2(y, x)`` about it; a fisheye puts it at radius ``r(theta)`` from the principal point in the
direction ``phi``:

- ``pinhole``: ``r = f tan(theta)``, i.e. ``K @ X``; the default, its labels unchanged.
- ``fisheye_equidistant`` (Cycles' "Fisheye Equidistant"): the field of view ``fov`` spans the
  image's width and height, ``x = cx + W (theta / fov) cos(phi)``, ``y = cy + H (theta / fov)
  sin(phi)`` (round on a square image).
- ``fisheye_equisolid`` (Cycles' "Fisheye Equisolid", most real fisheyes): ``r_mm = 2 f_mm
  sin(theta / 2)`` on the sensor, ``px_per_mm = max(W, H) / sensor_mm``.
- ``fisheye_polynomial`` (Cycles' "Fisheye Lens Polynomial", a calibrated lens):
  ``theta = -(k0 + k1 r + k2 r^2 + k3 r^3 + k4 r^4)``, r in mm on the sensor; inverted here by
  Newton's method.
- ``brown_conrady``: a pinhole with lens distortion, OpenCV's model and coefficient order
  ``(k1, k2, p1, p2, k3)`` on the normalised coordinates ``x = X / Z``, ``y = Y / Z``:
  ``x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)`` (and y alike),
  then ``K``. Cycles has no such camera: the renderer draws a larger pinhole image and resamples
  it (``bedlamcc.render.distortion``). Its depth is planar, as the pinhole's.

Every fisheye sees only rays with ``theta <= fov / 2`` (Cycles renders nothing beyond); points
there, and points at the camera centre, are not ``valid``. Depth under a fisheye is the distance
along the ray (Cycles' Z pass for panoramic cameras), under the pinhole the planar depth z.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

NEAR = 1e-3
"""m: points nearer than this to the camera centre (pinhole: to its plane) are not valid; the
rasteriser drops faces with such a vertex (bedlamcc.raster)."""

PINHOLE = "pinhole"
BROWN_CONRADY = "brown_conrady"
FISHEYE_MODELS = ("fisheye_equidistant", "fisheye_equisolid", "fisheye_polynomial")
LENS_MODELS = (PINHOLE, BROWN_CONRADY, *FISHEYE_MODELS)
CYCLES_PANORAMA_TYPES = {"fisheye_equidistant": "FISHEYE_EQUIDISTANT",
                         "fisheye_equisolid": "FISHEYE_EQUISOLID",
                         "fisheye_polynomial": "FISHEYE_LENS_POLYNOMIAL"}
"""Blender's ``Camera.panorama_type`` of each fisheye model."""


@dataclass(frozen=True)
class Lens:
    """One sample's lens: the model and its parameters (see the module docstring).

    fov_deg: the fisheye's full field of view, degrees. f_mm: the equisolid focal length, mm.
    polynomial: k0..k4 of the polynomial model (radians against mm). distortion: (k1, k2, p1,
    p2, k3) of the Brown-Conrady model and oversample, the render pixels per output pixel of its
    resampled pinhole render (bedlamcc.render.distortion). sensor_mm: the square sensor's side, spanning the image's
    larger side. The pinhole's (and Brown-Conrady's) focal length is in ``K``.
    """

    model: str = PINHOLE
    fov_deg: float = 180.0
    f_mm: float = 10.5
    polynomial: tuple[float, ...] = field(default=(0.0, -0.0193, 0.0, 0.0, 0.0))
    sensor_mm: float = 36.0
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))
    oversample: int = 3

    def record(self) -> dict:
        """The lens as stored in a sample's camera labels (plain JSON types)."""
        out = asdict(self)
        out["polynomial"] = [float(k) for k in self.polynomial]
        out["distortion"] = [float(k) for k in self.distortion]
        return out

    @classmethod
    def from_record(cls, record: dict | None) -> "Lens":
        """The lens of a stored record; ``None`` (every sample before lenses) is the pinhole."""
        if record is None:
            return cls()
        return cls(**{**record, "polynomial": tuple(record.get("polynomial", cls.polynomial)),
                      "distortion": tuple(record.get("distortion", cls.distortion))})

    @property
    def is_pinhole(self) -> bool:
        return self.model == PINHOLE

    @property
    def is_fisheye(self) -> bool:
        return self.model in FISHEYE_MODELS


def pinhole_project(points, K):
    """Pinhole projection ``(N, 3)`` camera points -> ``(N, 2)`` pixels, ``K @ X``; numpy or
    torch (``bedlamcc.raster.project``)."""
    p = points @ K.T
    return p[:, :2] / p[:, 2:3]


def _angles(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta (angle from +z), phi (azimuth about +z, from +x towards +y) and the distance of
    camera points (N, 3)."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    return np.arctan2(np.hypot(x, y), z), np.arctan2(y, x), np.linalg.norm(points, axis=1)


def polynomial_radius(theta: np.ndarray, k: tuple[float, ...], iterations: int = 30) -> np.ndarray:
    """r (mm) with ``-(k0 + k1 r + ... + k4 r^4) = theta`` (Newton's method from the linear
    term's root; the polynomials of real lenses are monotonic over their field)."""
    k0, k1, k2, k3, k4 = (float(v) for v in k)
    r = (-np.asarray(theta, np.float64) - k0) / k1
    for _ in range(iterations):
        value = k0 + k1 * r + k2 * r**2 + k3 * r**3 + k4 * r**4 + theta
        slope = k1 + 2 * k2 * r + 3 * k3 * r**2 + 4 * k4 * r**3
        r = r - value / slope
    return r


def project(points_cam, lens: Lens, K, image_size) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) of camera points (N, 3) m, and whether each is ``valid`` (N,) bool: in front
    of the pinhole's plane, or inside the fisheye's field. ``K`` gives the principal point (and
    the pinhole's focal length); ``image_size`` is ``(W, H)`` px."""
    points = np.asarray(points_cam, np.float64)
    K = np.asarray(K, np.float64)
    width, height = image_size
    if lens.is_pinhole:
        with np.errstate(divide="ignore", invalid="ignore"):
            return pinhole_project(points, K), points[:, 2] > NEAR
    if lens.model == BROWN_CONRADY:
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = distort(points[:, 0] / points[:, 2], points[:, 1] / points[:, 2], lens.distortion)
        return np.stack([K[0, 0] * x + K[0, 2], K[1, 1] * y + K[1, 2]], axis=1), points[:, 2] > NEAR
    theta, phi, distance = _angles(points)
    if lens.model == "fisheye_equidistant":
        fov = np.radians(lens.fov_deg)
        rx, ry = width * theta / fov, height * theta / fov
    else:
        px_per_mm = max(width, height) / lens.sensor_mm
        if lens.model == "fisheye_equisolid":
            radius_mm = 2 * lens.f_mm * np.sin(theta / 2)
        else:
            radius_mm = polynomial_radius(theta, lens.polynomial)
        rx = ry = radius_mm * px_per_mm
    uv = np.stack([K[0, 2] + rx * np.cos(phi), K[1, 2] + ry * np.sin(phi)], axis=1)
    return uv, (theta <= np.radians(lens.fov_deg) / 2) & (distance > NEAR)


def distort(x: np.ndarray, y: np.ndarray, coefficients) -> tuple[np.ndarray, np.ndarray]:
    """Brown-Conrady (OpenCV) distortion of normalised coordinates ``x, y``; coefficients
    ``(k1, k2, p1, p2, k3)``."""
    k1, k2, p1, p2, k3 = (float(c) for c in coefficients)
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)


def distortion_jacobian(x: np.ndarray, y: np.ndarray, coefficients) -> tuple[np.ndarray, ...]:
    """The partial derivatives ``(dxd/dx, dxd/dy, dyd/dx, dyd/dy)`` of :func:`distort`."""
    k1, k2, p1, p2, k3 = (float(c) for c in coefficients)
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    slope = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d radial / d r^2
    cross = 2 * x * y * slope + 2 * p1 * x + 2 * p2 * y
    return (radial + 2 * x * x * slope + 2 * p1 * y + 6 * p2 * x, cross,
            cross, radial + 2 * y * y * slope + 6 * p1 * y + 2 * p2 * x)


def undistort(xd: np.ndarray, yd: np.ndarray, coefficients, iterations: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """The normalised coordinates that :func:`distort` takes to ``xd, yd``: Newton's method on
    the 2D map from ``(xd, yd)`` (exact to float precision where the distortion does not fold the
    image over, which ``bedlamcc.render.distortion`` checks by distorting the result again)."""
    xd, yd = np.asarray(xd, np.float64), np.asarray(yd, np.float64)
    x, y = xd.copy(), yd.copy()
    with np.errstate(all="ignore"):
        for _ in range(iterations):
            fx, fy = distort(x, y, coefficients)
            a, b, c, d = distortion_jacobian(x, y, coefficients)
            det = a * d - b * c
            ex, ey = xd - fx, yd - fy
            x, y = x + (d * ex - b * ey) / det, y + (a * ey - c * ex) / det
    return x, y


def radial_fold(coefficients) -> float:
    """The undistorted radius where the radial part of the distortion stops growing (its
    image folds over beyond), or inf: the first root of d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)]."""
    k1, k2, _, _, k3 = (float(c) for c in coefficients)
    r = np.linspace(0.0, 20.0, 20001)
    growth = 1 + 3 * k1 * r**2 + 5 * k2 * r**4 + 7 * k3 * r**6
    stops = np.flatnonzero(growth <= 0)
    return float(r[stops[0]]) if len(stops) else math.inf


def depth_along(points_cam, lens: Lens) -> np.ndarray:
    """Each point's depth as the lens's depth pass measures it (N,) m: the planar z under the
    pinhole (with or without distortion), the distance from the camera centre under a fisheye."""
    points = np.asarray(points_cam, np.float64)
    return np.linalg.norm(points, axis=1) if lens.is_fisheye else points[:, 2]


def focal_px(lens: Lens, f_mm: float, image_size) -> float:
    """The lens's scale at the image centre, px per radian there (``K[0, 0]`` of its labels):
    the pinhole's ``f_mm / sensor_mm * max(W, H)``; ``W / fov`` for the equidistant fisheye;
    the same formula with the lens's own f_mm for the equisolid one; ``-1 / k1`` mm per radian
    for the polynomial one; the pinhole's for Brown-Conrady."""
    width, height = image_size
    px_per_mm = max(width, height) / lens.sensor_mm
    if lens.model == "fisheye_equidistant":
        return width / np.radians(lens.fov_deg)
    if lens.model == "fisheye_equisolid":
        return lens.f_mm * px_per_mm
    if lens.model == "fisheye_polynomial":
        return -px_per_mm / lens.polynomial[1]
    return f_mm * px_per_mm
