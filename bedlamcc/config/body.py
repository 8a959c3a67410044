"""The ``body:`` section of the dataset YAML: which body model, its shape distribution and
the pose source. Every numeric field is range-checked (``bedlamcc.config.bounds``: the range,
unit and reason); units are in the descriptions."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from bedlamcc.config import bounds as B
from bedlamcc.config.base import Strict, UnitRange  # noqa: F401  (UnitRange re-exported)
from bedlamcc.config.bounds import bounded, bounded_range


class _Section(Strict):
    """A strict body-config section (unknown keys are errors)."""


class AnnyConfig(_Section):
    """Anny phenotype distribution. Phenotypes are Anny's own units in [0, 1], each drawn
    uniformly in its range. Age: Anny's calibration maps 0.67 -> 16 years, 0.77 -> 18,
    0.83 -> 64, 1.0 -> 110 (piecewise linear), so the default range is adults of 18-78."""

    female_probability: bounded(B.PROBABILITY) = Field(0.5, description="probability that a "
                                                       "body is female")
    gender_spread: bounded(B.GENDER_SPREAD) = Field(0.15, description=(
        "Anny gender value: U(0, spread) for males, U(1 - spread, 1) for females "
        "(0 = male, 1 = female, in between = blends)"))
    age: bounded_range(B.PHENOTYPE) = Field((0.77, 0.88), description="Anny age parameter (see above)")
    muscle: bounded_range(B.PHENOTYPE) = Field((0.1, 0.9), description="0 = least, 1 = most muscular")
    weight: bounded_range(B.PHENOTYPE) = Field((0.1, 0.9), description="0 = thinnest, 1 = heaviest")
    height: bounded_range(B.PHENOTYPE) = Field((0.22, 0.55), description=(
        "0 = shortest, 1 = tallest; about 1.1 m per unit, the default giving adult men of "
        "1.58-1.96 m and women of 1.46-1.83 m"))
    proportions: bounded_range(B.PHENOTYPE) = Field((0.2, 0.8), description="0 = ideal, 1 = "
                                                    "uncommon proportions")


class SmplxConfig(_Section):
    """SMPL-X with the user's own model file (from smpl-x.is.tue.mpg.de, never shipped)."""

    model_path: Path | None = Field(None, description=(
        "SMPL-X .npz file, or a folder holding SMPLX_{NEUTRAL,MALE,FEMALE}.npz"))
    gender: Literal["neutral", "male", "female"] = Field("neutral", description="which "
                                                         "SMPL-X model file")
    num_betas: bounded(B.NUM_BETAS, int) = Field(10, description=(
        "shape coefficients used (capped by the file's shape space)"))
    beta_std: bounded(B.BETA_STD) = Field(1.0, description="std of each beta, N(0, std)")
    beta_clip: bounded(B.BETA_CLIP) = Field(3.0, description="|beta| is clipped to this")


NINE_ARCHETYPES: tuple[str, ...] = ("standing", "walking", "sitting", "sitting_floor", "crouching",
                                     "kneeling", "reaching", "waving", "selfie")
"""The original nine archetypes (the ``cpu-study`` and ``far-study`` data use only these)."""
ARCHETYPE_NAMES: tuple[str, ...] = NINE_ARCHETYPES + (
    "phone", "phone_call", "pointing", "arms_crossed", "hands_on_hips", "hands_behind_head",
    "thinking", "drinking", "carrying", "stretching", "looking_back", "leaning", "bending",
    "running", "jumping", "throwing", "kicking", "tennis", "boxing", "dancing", "lunge", "one_leg",
    "laptop", "eating", "sitting_leaning_back", "tying_shoe", "kneeling_one", "hugging_knees",
    "crawling", "plank", "lying_back", "lying_side")
"""Names of the procedural pose archetypes (their poses: ``bedlamcc.bodies.archetypes``, which
checks at import that it defines exactly these)."""


NINE_WEIGHTS: dict[str, float] = {"standing": 3.0, "walking": 2.0, "sitting": 1.5, "sitting_floor": 0.5,
                                 "crouching": 1.0, "kneeling": 0.5, "reaching": 1.0, "waving": 1.0,
                                 "selfie": 1.0}
"""The archetype weights of the original nine (``cpu-study`` and ``far-study`` keep them)."""

POSE_KINDS: tuple[str, ...] = ("archetype", "composed", "blend", "continuous")
"""How a procedural pose is made (``bedlamcc.bodies.poses.ProceduralPoses``): an archetype plus
noise; the legs of one archetype with the trunk and arms of another; a blend between two
archetypes of the same support; the legs of an archetype with every other joint drawn within
its limits around the middle of each range."""


def _default_archetypes() -> dict[str, float]:
    return {name: 2.0 if name in ("standing", "walking", "sitting") else 1.0 for name in ARCHETYPE_NAMES}


def _default_mix() -> dict[str, float]:
    return {"archetype": 0.1, "composed": 0.15, "blend": 0.05, "continuous": 0.7}


def _known_weights(value: dict[str, float], known: tuple[str, ...], what: str) -> dict[str, float]:
    """``value`` when its names are all ``known`` and one weight is > 0; ValueError otherwise."""
    unknown = sorted(set(value) - set(known))
    if unknown:
        raise ValueError(f"unknown {what}s {unknown}; known: {list(known)}")
    if not any(w > 0 for w in value.values()):
        raise ValueError(f"at least one {what} needs a weight > 0")
    return value


class PoseConfig(_Section):
    """Where poses come from: ``procedural`` (no data needed: ``mix`` of the ``POSE_KINDS`` over
    the weighted ``archetypes``) or ``motion`` files (AMASS / BEDLAM SMPL-X npz, see
    ``bedlamcc.bodies.motion``)."""

    source: Literal["procedural", "motion"] = Field("procedural", description="procedural "
                                                    "archetypes or motion files")
    archetypes: dict[str, bounded(B.WEIGHT)] = Field(
        default_factory=_default_archetypes, description=(
            "relative weight of each archetype (missing ones: 0): " + ", ".join(ARCHETYPE_NAMES)))
    mix: dict[str, bounded(B.WEIGHT)] = Field(default_factory=_default_mix, description=(
        "relative weight of each way of making a pose (missing ones: 0): " + ", ".join(POSE_KINDS)))
    continuous_spread: bounded(B.SPREAD) = Field(0.35, description=(
        "continuous poses: std of each trunk, head and arm axis-angle component around the "
        "middle of its limits, as a fraction of the limit range, times the joint's "
        "poses.CONTINUOUS_SCALE (truncated at the limits)"))
    continuous_leg_spread: bounded(B.SPREAD) = Field(0.18, description=(
        "continuous poses: std of each leg axis-angle component around a blend of two "
        "archetypes' legs, as a fraction of the limit range (truncated at the limits)"))
    balance: bool = Field(True, description=(
        "reject poses of standing archetypes whose lowest points are not the feet or whose "
        "centre of mass is not over them (bedlamcc.bodies.poses.stands_balanced)"))
    noise_deg: bounded(B.POSE_NOISE) = Field(12.0, description=(
        "std of the Gaussian noise added to each axis-angle component, degrees "
        "(scaled per joint, see poses.NOISE_SCALE)"))
    mirror_probability: bounded(B.PROBABILITY) = Field(0.5, description=(
        "probability of swapping left and right in a procedural pose"))
    max_tries: bounded(B.MAX_TRIES, int) = Field(20, description=(
        "draws tried before falling back to the noise-free archetype (for composed, blended and "
        "continuous poses: the one carrying the body) when every draw self-intersects (or, "
        "with balance, is not balanced)"))
    motion_files: list[Path] = Field(default_factory=list, description=(
        "SMPL-X motion npz files (source: motion)"))
    motion_fps: bounded(B.FPS, float | None) = Field(30.0, description=(
        "target rate of the motion frames drawn, frames per second: a file captured at R fps "
        "keeps every round(R / motion_fps)-th frame (at least every frame); null keeps every "
        "frame, as do files without a frame rate (BEDLAM labels). Mocap at 120 fps has "
        "near-duplicate neighbouring frames"))

    @field_validator("archetypes")
    @classmethod
    def _known_archetypes(cls, value: dict[str, float]) -> dict[str, float]:
        return _known_weights(value, ARCHETYPE_NAMES, "archetype")

    @field_validator("mix")
    @classmethod
    def _known_kinds(cls, value: dict[str, float]) -> dict[str, float]:
        return _known_weights(value, POSE_KINDS, "pose kind")

    @model_validator(mode="after")
    def _motion_needs_files(self) -> "PoseConfig":
        if self.source == "motion" and not self.motion_files:
            raise ValueError("pose.source is 'motion' but pose.motion_files is empty")
        return self


class BodyConfig(_Section):
    """The ``body:`` section of the dataset YAML."""

    model: Literal["anny", "smplx"] = Field("anny", description="anny (free, shipped) or "
                                            "smplx (your own model file)")
    anny: AnnyConfig = Field(default_factory=AnnyConfig)
    smplx: SmplxConfig = Field(default_factory=SmplxConfig)
    pose: PoseConfig = Field(default_factory=PoseConfig)
