"""The physical limits of every number in the dataset config, in one table.

A ``Limit`` is a closed range [low, high] with its unit and the reason for it. Fields take it
through ``bounded`` (a number) or ``bounded_range`` (a [low, high] pair drawn uniformly), which
declare the bounds to pydantic (``ge``/``le``) and attach the ``Limit``; a value outside gets
pydantic's message, the range and the reason on one line (``limit_at``, used by
``bedlamcc.config.base.describe_error``). ``numbers`` lists every number of a config model with
its ``Limit``, so a field added without one is found (tests/test_config_bounds.py).
"""
from __future__ import annotations

import functools
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Iterator

from pydantic import AfterValidator, BaseModel, Field


@dataclass(frozen=True)
class Limit:
    """A number's allowed range [low, high] (both included), its unit and why."""

    low: float
    high: float
    unit: str
    reason: str

    def allowed(self) -> str:
        """``allowed [low, high] unit``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"allowed [{_number(self.low)}, {_number(self.high)}]{unit}"

    def describe(self) -> str:
        """``allowed [low, high] unit: reason``."""
        return f"{self.allowed()}: {self.reason}"


def _number(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def ordered_range(value: tuple[float, float]) -> tuple[float, float]:
    """``value`` when it is [low, high] with low <= high; ValueError otherwise."""
    if value[0] > value[1]:
        raise ValueError(f"range must be [low, high] with low <= high, got {list(value)}")
    return value


def bounded(limit: Limit, kind: typing.Any = float):
    """The type ``kind`` (float, int or float | None) held within ``limit``."""
    return Annotated[kind, Field(ge=limit.low, le=limit.high), limit]


def bounded_range(limit: Limit):
    """[low, high], both within ``limit`` and low <= high (sampled uniformly)."""
    return Annotated[tuple[bounded(limit), bounded(limit)], AfterValidator(ordered_range)]


# --- the table ---------------------------------------------------------------------------------
# distances and heights, metres
DISTANCE = Limit(0.05, 100.0, "m", "camera to pelvis: nearer than 5 cm is inside the body, "
                 "beyond 100 m a person is a few pixels tall")
MIN_HEIGHT = Limit(0.0, 5.0, "m", "camera height above the ground: a person is under 2.5 m tall, "
                   "a camera kept above 5 m no longer sees them at the distances drawn")
MIN_CLEARANCE = Limit(0.0, 5.0, "m", "least camera-to-skin distance: it must stay below the "
                      "distances drawn, and 5 m already refuses every close-range camera")
MIN_PELVIS_DEPTH = Limit(0.01, 5.0, "m", "the pelvis this far in front of the camera (> 0: in "
                         "front); beyond 5 m every close camera falls back to aiming at the pelvis")
MOUNT_OFFSET = Limit(-0.5, 0.5, "m", "a body-worn camera's offset from the head joint: beyond half a "
                     "metre it is no longer worn")
AIM_OFFSET = Limit(-2.0, 2.0, "m", "moves the aim within a person's height")
AIM_NOISE = Limit(0.0, 5.0, "m (m·m with per_distance)", "beyond 5 the camera aims away from the "
                  "person (the released script uses 5 m·m)")
# angles, degrees
TURN = Limit(-720.0, 720.0, "deg", "an angle about the vertical, taken modulo 360: two turns "
             "either way express every range")
POLAR = Limit(0.0, 180.0, "deg", "from +Z: 0 is straight above the pelvis, 180 straight below")
PITCH = Limit(-180.0, 180.0, "deg", "elevation: -90 is straight down; past it the direction "
              "goes on over to the other side (the released script draws -160..-10)")
POSE_NOISE = Limit(0.0, 45.0, "deg", "std per axis-angle component: beyond 45 degrees the "
                   "archetype is lost in the noise")
# lens
SENSOR = Limit(1.0, 100.0, "mm", "sensor side: phones ~5 mm, full frame 36 mm, medium format ~54 mm")
MM_PER_M = Limit(1.0, 200.0, "mm/m", "dolly zoom (paper: 15): 1 is wider than 170 degrees at 1 m, "
                 "200 a 2 m lens at 10 m")
JITTER = Limit(0.1, 10.0, "x", "factor on the dolly-zoom focal length: 10 either way makes the "
               "person 10 times larger or smaller than framed")
FISHEYE_FOV = Limit(10.0, 360.0, "degrees", "a fisheye's full field of view: 180 sees the half "
                    "space in front, body-worn cameras 180-220, 360 every direction")
FISHEYE_MM = Limit(0.01, 100.0, "mm", "equisolid fisheye focal length (Blender's range; real fisheyes "
                   "4.5-16 mm on 36 mm)")
POLYNOMIAL = Limit(-10.0, 10.0, "rad/mm^k", "coefficient of theta(r) = -(k0 + k1 r + ... + k4 r^4), r in "
                   "mm (Blender's default lens: k1 = -0.0193)")
RADIAL = Limit(-1.0, 1.0, "", "Brown-Conrady radial coefficient k1, k2 or k3 (OpenCV): phone and "
               "action cameras -0.5..0.3; beyond 1 the image folds over near its edge")
TANGENTIAL = Limit(-0.1, 0.1, "", "Brown-Conrady tangential coefficient p1 or p2 (OpenCV): a tilted "
                   "lens, a few 1e-3 in real calibrations")
OVERSAMPLE = Limit(1, 5, "x", "Brown-Conrady: render pixels per output pixel; Cycles' time grows with "
                   "its square, mask edges move by up to 1/(2x) px (3: IoU >= 0.98 at 128 px)")
# light
SKY = Limit(0.0, 100.0, "x", "factor on the HDRI as captured (1); 0 is a dark sky, "
            "100 over-exposes every sky")
SUN = Limit(0.0, 1000.0, "W/m²", "irradiance: clear noon sunlight is about 1000 W/m²")
COLOUR = Limit(0.0, 1.0, "", "a linear colour channel")
# shares and weights
PROBABILITY = Limit(0.0, 1.0, "", "a probability or share of samples")
PHENOTYPE = Limit(0.0, 1.0, "", "Anny's phenotype parameters are defined on [0, 1]")
GENDER_SPREAD = Limit(0.0, 0.5, "", "half of Anny's gender axis: beyond it males and females overlap")
SPREAD = Limit(0.0, 1.0, "", "a fraction of each joint's limit range")
WEIGHT = Limit(0.0, 1000.0, "", "a relative weight: ratios beyond 1000:1 are better written as 0")
BETA_STD = Limit(0.0, 5.0, "", "SMPL-X shape std: bodies beyond 5 std are implausible")
BETA_CLIP = Limit(0.0, 10.0, "", "|beta| cap: SMPL-X shape spaces are fitted within a few std")
# counts
SEED = Limit(0, 2**63 - 1, "", "a signed 64-bit integer, which every reader of the labels and "
             "manifests (numpy, torch, JSON parsers) holds")
NUM_SAMPLES = Limit(1, 10**9, "samples", "sample keys have 9 digits")
SHARD_SIZE = Limit(1, 100_000, "samples", "a shard is one tar file rendered by one task")
IDENTITIES = Limit(0, 10**7, "identities", "a fixed pool repeats bodies across samples (0 = a new "
                   "body per sample); beyond 10^7 it is no longer a pool")
RESTART = Limit(1, 10**7, "samples", "render processes restart so memory cannot creep; one that "
                "lives for 10^7 samples never does")
SPP = Limit(1, 4096, "samples per pixel", "beyond 4096 Cycles' noise is below 8-bit quantisation")
MIN_SPP = Limit(0, 4096, "samples per pixel", "adaptive sampling's floor, within the range of "
                "render.samples (0 = Cycles' own choice)")
THREADS = Limit(0, 256, "threads", "0 = all cores; no machine gives one worker more than 256")
BOUNCES = Limit(0, 64, "bounces", "beyond 64 bounces light carries no visible energy")
NOISE_THRESHOLD = Limit(0.0, 1.0, "", "Cycles' adaptive noise threshold (0 = off)")
RESOLUTION = Limit(16, 8192, "px", "below 16 px a person is a blob, above 8192 px one frame "
                   "needs gigabytes of render memory")
NUM_BETAS = Limit(1, 300, "coefficients", "SMPL-X shape spaces have at most 300")
MAX_TRIES = Limit(1, 1000, "draws", "more only slows the sampler on a pose that cannot be met")
FPS = Limit(0.1, 1000.0, "fps", "mocap is captured at up to ~1000 fps; below 0.1 fps a clip "
            "keeps one frame in 10 s")


# --- walking a model ---------------------------------------------------------------------------

def _strip(annotation, metadata: list) -> tuple[typing.Any, list]:
    """The annotation without Annotated (its metadata added) and without ``| None``."""
    while True:
        if typing.get_origin(annotation) is Annotated:
            metadata = [*metadata, *annotation.__metadata__]
            annotation = annotation.__origin__
        elif typing.get_origin(annotation) in (typing.Union, types.UnionType):
            inner = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(inner) != 1:
                return annotation, metadata
            annotation = inner[0]
        else:
            return annotation, metadata


def numbers(model: type[BaseModel], prefix: tuple[str, ...] = ()) -> Iterator[tuple[str, Limit | None]]:
    """(key path, its Limit or None) of every number in ``model`` and its sections; pair
    elements are ``key.0`` and ``key.1``, mapping values ``key.*``."""
    for name, field in model.model_fields.items():
        yield from _numbers(field.annotation, list(field.metadata), (*prefix, name))


def _numbers(annotation, metadata: list, path: tuple[str, ...]):
    annotation, metadata = _strip(annotation, metadata)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield from numbers(annotation, path)
    elif annotation in (int, float):  # not bool
        yield ".".join(path), next((m for m in metadata if isinstance(m, Limit)), None)
    elif typing.get_origin(annotation) is tuple:
        for i, item in enumerate(typing.get_args(annotation)):
            yield from _numbers(item, [], (*path, str(i)))
    elif typing.get_origin(annotation) in (list, dict):
        yield from _numbers(typing.get_args(annotation)[-1], [], (*path, "*"))


@functools.cache
def limits(model: type[BaseModel]) -> dict[str, Limit | None]:
    """``numbers(model)`` as a mapping (key path -> Limit or None)."""
    return dict(numbers(model))


def limit_at(model: type[BaseModel], loc: tuple) -> Limit | None:
    """The Limit of the number at pydantic's error location ``loc`` in ``model``, if any."""
    parts = [str(p) for p in loc]
    table = limits(model)
    return table.get(".".join(parts)) or table.get(".".join([*parts[:-1], "*"]))
