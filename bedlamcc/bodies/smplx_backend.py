"""SMPL-X backend: the ``smplx`` package with the user's own (licensed) SMPL-X model file.

The file is checked before loading: ``REQUIRED_KEYS`` must all be present and ``shapedirs``
must hold >= 20 columns (10 shape + 10 expression, as in SMPL-X v1.0; v1.1 has 400). Posing is
smplx's linear blend skinning with the 22 body joints from the pose, a neutral jaw and eyes
and smplx's mean hand pose (``flat_hand_mean=False``), no expression; vertices and joints are
turned from SMPL-X's Y-up frame into the body frame by ``SMPLX_TO_BODY``.

Parts: joints 0-21 are their own parts, jaw and eyes belong to the head, the 15 finger joints of
each hand to ``left_hand`` / ``right_hand``. ``uv`` is None: SMPL-X's npz carries no UVs.
"""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import roma
import torch

from bedlamcc.bodies.base import PART_NAMES, SMPLX_TO_BODY, BodyModel
from bedlamcc.config.body import SmplxConfig
from bedlamcc.errors import ModelFileError, ModelFileNotFoundError

REQUIRED_KEYS = (
    "v_template", "f", "J_regressor", "weights", "kintree_table", "shapedirs", "posedirs",
    "hands_componentsl", "hands_componentsr", "hands_meanl", "hands_meanr",
    "lmk_faces_idx", "lmk_bary_coords",
)
NUM_JOINTS = 55
MIN_SHAPEDIRS = 20
_WHERE_FROM = ("SMPL-X model files are licensed and not shipped: register at "
               "https://smpl-x.is.tue.mpg.de, download the SMPL-X npz models and point "
               "body.smplx.model_path at one (or at their folder)")

JOINT_PART = np.array(list(range(22)) + [PART_NAMES.index("head")] * 3
                      + [PART_NAMES.index("left_hand")] * 15
                      + [PART_NAMES.index("right_hand")] * 15, np.uint8)
"""Part id of each of SMPL-X's 55 joints."""


class SmplxModelNotFoundError(ModelFileNotFoundError):
    """No SMPL-X model file where the config says (message names the path and the website)."""


class SmplxModelError(ModelFileError):
    """A SMPL-X model file that is not one (message names the path and what is wrong)."""


_GENDERED_NAME = re.compile(r"^smplx_(neutral|male|female)\.npz$", re.IGNORECASE)


def resolve_model_file(cfg: SmplxConfig) -> Path:
    """The npz to load: ``model_path`` itself, or ``SMPLX_{GENDER}.npz`` inside that folder.

    Refuses a ``.pkl`` (only npz is read: unpickling a file can run code), a file whose name
    says another gender than ``body.smplx.gender``, and a folder without the gender's file
    (naming the model files it does hold)."""
    if cfg.model_path is None:
        raise SmplxModelNotFoundError(f"body.model is 'smplx' but body.smplx.model_path is not "
                                      f"set. {_WHERE_FROM}.")
    path = Path(cfg.model_path).expanduser()
    if path.is_dir():
        return _model_in_folder(path, cfg.gender)
    if path.suffix.lower() == ".pkl":
        raise SmplxModelError(f"{path}: only .npz SMPL-X model files are read (loading a .pkl "
                              f"runs pickle, which can execute code); the SMPL-X download "
                              f"offers the npz version of the same model")
    if not path.is_file():
        raise SmplxModelNotFoundError(f"SMPL-X model file not found: {path}. {_WHERE_FROM}.")
    named = _GENDERED_NAME.match(path.name)
    if named and named.group(1).lower() != cfg.gender:
        raise SmplxModelError(f"{path.name} is the {named.group(1).lower()} SMPL-X model but "
                              f"body.smplx.gender is {cfg.gender!r}: set "
                              f"body.smplx.gender={named.group(1).lower()} or point "
                              f"body.smplx.model_path at SMPLX_{cfg.gender.upper()}.npz")
    return path


def _model_in_folder(folder: Path, gender: str) -> Path:
    """``SMPLX_{GENDER}.npz`` in ``folder``, or an error naming the model files found."""
    path = folder / f"SMPLX_{gender.upper()}.npz"
    if path.is_file():
        return path
    found = sorted(p.name for p in folder.iterdir() if p.suffix.lower() in (".npz", ".pkl"))
    genders = [m.group(1).lower() for m in map(_GENDERED_NAME.match, found) if m]
    hint = (f"set body.smplx.gender to one of {genders}" if genders else _WHERE_FROM)
    raise SmplxModelNotFoundError(f"no SMPLX_{gender.upper()}.npz in {folder} (body.smplx.gender "
                                  f"is {gender!r}; model files there: {found or 'none'}): {hint}")


def _array_shapes(path: Path) -> dict[str, tuple]:
    """Shape of each required array present in the npz at ``path``, and the keys it has."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: (data[key].shape if key in REQUIRED_KEYS else None)
                    for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise SmplxModelError(f"{path} is not a readable SMPL-X npz file ({error}). "
                              f"{_WHERE_FROM}.") from error


def check_model_file(path: Path) -> None:
    """Raise ``SmplxModelError`` unless ``path`` is an npz with SMPL-X's keys and shapes."""
    shapes = _array_shapes(path)
    missing = [key for key in REQUIRED_KEYS if key not in shapes]
    if missing:
        raise SmplxModelError(f"{path} is not a SMPL-X model file: missing keys {missing} "
                              f"(found {sorted(shapes)}). {_WHERE_FROM}.")
    problems = _shape_problems(shapes)
    if problems:
        raise SmplxModelError(f"{path} is not a SMPL-X model file: {'; '.join(problems)}. "
                              f"{_WHERE_FROM}.")


def sanitized_copy(path: Path, folder: Path) -> Path:
    """``folder/model.npz`` holding only ``REQUIRED_KEYS`` of ``path``, read without pickle.

    ``smplx.SMPLX`` loads its file with ``allow_pickle=True`` and touches every array, so a
    user's file (real ones carry pickled extras such as ``joint2num``) never reaches it."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: np.asarray(data[key]) for key in REQUIRED_KEYS}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise SmplxModelError(f"{path}: cannot read its plain arrays ({error})") from None
    copy = folder / "model.npz"
    np.savez(copy, **arrays)
    return copy


def _shape_problems(shapes: dict[str, tuple]) -> list[str]:
    """What is wrong with the array shapes of a SMPL-X file (empty when nothing)."""
    n_vertices = shapes["v_template"][0]
    expected = {"kintree_table": (2, NUM_JOINTS), "weights": (n_vertices, NUM_JOINTS),
                "J_regressor": (NUM_JOINTS, n_vertices)}
    problems = [f"{key} has shape {shapes[key]}, expected {want}"
                for key, want in expected.items() if tuple(shapes[key]) != want]
    if len(shapes["shapedirs"]) != 3 or shapes["shapedirs"][2] < MIN_SHAPEDIRS:
        problems.append(f"shapedirs has shape {shapes['shapedirs']}, expected "
                        f"({n_vertices}, 3, >= {MIN_SHAPEDIRS})")
    return problems


def _import_smplx():
    """The ``smplx`` package, with install advice when it is missing."""
    try:
        import smplx
        import smplx.lbs  # noqa: F401
    except ImportError as error:
        raise ImportError("body.model 'smplx' needs the smplx package: "
                          "pip install 'bedlamcc[smplx]'") from error
    return smplx


class SmplxBodyModel(BodyModel):
    """SMPL-X bodies: betas ~ N(0, beta_std) clipped to +-beta_clip, the configured gender.
    ``forward`` takes (B, num_betas) betas."""

    name = "smplx"

    def __init__(self, cfg: SmplxConfig, pose_source) -> None:
        super().__init__(pose_source)
        smplx = _import_smplx()
        path = resolve_model_file(cfg)
        check_model_file(path)
        self.cfg = cfg
        self.model_file = path
        with tempfile.TemporaryDirectory(prefix="bedlamcc-smplx-") as folder, \
                contextlib.redirect_stdout(io.StringIO()):  # smplx prints its own warnings
            self.smplx = smplx.SMPLX(str(sanitized_copy(path, Path(folder))), gender=cfg.gender,
                                     num_betas=cfg.num_betas, use_pca=False,
                                     flat_hand_mean=False, ext="npz")
        self._lbs = smplx.lbs.lbs
        self.num_betas = self.smplx.num_betas
        if self.num_betas < cfg.num_betas:
            self.notes.append(f"{path.name} has {self.num_betas} shape components: "
                              f"body.smplx.num_betas={cfg.num_betas} uses {self.num_betas}")
        self.faces = np.asarray(self.smplx.faces, np.int32)
        self.vertex_part = JOINT_PART[self.smplx.lbs_weights.argmax(1).cpu().numpy()]
        self.uv = None
        self.register_buffer("smplx_to_body", torch.tensor(SMPLX_TO_BODY, dtype=torch.float32),
                             persistent=False)

    def sample_shape(self, rng: np.random.Generator) -> tuple[str, dict]:
        cfg = self.cfg
        betas = np.clip(rng.normal(0.0, cfg.beta_std, self.num_betas), -cfg.beta_clip,
                        cfg.beta_clip)
        return cfg.gender, {"betas": betas.tolist()}

    def shape_tensor(self, shapes: list[dict]) -> torch.Tensor:
        return torch.tensor([s["betas"] for s in shapes], dtype=torch.float32)

    def forward(self, shape: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        full_pose = torch.cat([pose, pose.new_zeros(len(pose), NUM_JOINTS - 22, 3)], 1)
        return self._skin(shape, full_pose.reshape(len(pose), -1) + self.smplx.pose_mean, True)

    def pose_rotmat(self, shape: torch.Tensor, rotations: torch.Tensor,
                    vertex_index: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        # pose_mean is zero on the 22 body joints: only jaw, eyes and hands carry a mean pose
        rest = roma.rotvec_to_rotmat(self.smplx.pose_mean[22 * 3:].view(-1, 3).to(rotations))
        full = torch.cat([rotations, rest.expand(len(rotations), -1, -1, -1)], 1)
        vertices, joints = self._skin(shape, full, False)
        return (vertices if vertex_index is None else vertices[:, vertex_index]), joints

    def _skin(self, shape: torch.Tensor, full_pose: torch.Tensor,
              pose2rot: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """smplx's LBS of all 55 joints (axis-angle (B, 165) or rotations (B, 55, 3, 3)), turned
        into the body frame; returns the vertices and the 22 body joints."""
        model = self.smplx
        vertices, joints = self._lbs(shape, full_pose, model.v_template, model.shapedirs,
                                     model.posedirs, model.J_regressor, model.parents,
                                     model.lbs_weights, pose2rot=pose2rot)
        c = self.smplx_to_body
        return vertices @ c.T, joints[:, :22] @ c.T
