"""F^pose: body shape and pose from the whole image, conditioned on the pelvis depth Tz.

Input: RGB images (B, 3, S, S) in [0, 1] (the whole image letterboxed, ``blade.pose.data``),
ImageNet normalisation inside; Tz (B,) metres. Output (:class:`PoseOutput`): ``shape`` (B, D)
(the dataset body model's shape vector), ``sixd`` (B, 22, 6) and ``rotations`` (B, 22, 3, 3):
row 0 the root orientation in the camera frame, rows 1..21 the SMPL-X parent-relative joint
rotations (``blade.pose.targets``).

- :class:`PoseRegressor`: a transformers ViT / DINOv2 backbone (:class:`TokenBackbone`) and an
  MLP head on the class token and the mean patch token, regressing offsets from a prior
  (shape: the middle of Anny's phenotype range, or zero betas; root: upright and facing the
  camera; other joints: rest). It ignores Tz: the ``base`` and ``finetune`` stages.
- :class:`ControlPoseNet` (stage ``control``, ControlNet-style as in BLADE): a frozen
  PoseRegressor (the base), a trainable copy of its backbone whose token embeddings get the
  :class:`TzEncoder` features added, and a :class:`ZeroMLP` that adds the copy's output tokens
  to the frozen backbone's before the frozen head. The zero MLP's last layer
  (:class:`ZeroLinear`) starts at zero, so at initialisation the output is exactly the base's
  for any Tz; training moves only the copy, the Tz MLPs and the zero MLP.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn
from transformers import Dinov2Config, Dinov2Model, ViTConfig, ViTModel

from bedlamcc.errors import CheckpointError
from blade.geometry.rotations import rotmat_to_6d, sixd_to_rotmat
from blade.pose.config import BackboneConfig, PoseModelConfig
from blade.tz.net import IMAGENET_MEAN, IMAGENET_STD

NUM_JOINTS = 22
UPRIGHT_FACING_CAMERA = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
"""Camera-frame root rotation of a body standing upright (SMPL-X y up -> camera -y) and facing
the camera (SMPL-X +z, the face direction -> camera -z): the root prior."""
SHAPE_PRIOR = {"anny": 0.5, "smplx": 0.0}
"""Prior value of every shape coordinate: mid-range phenotypes, or the mean SMPL-X body."""
CHECKED_PRETRAINED_KEYS = ("hidden_size", "num_hidden_layers", "num_attention_heads", "patch_size")


@dataclass
class PoseOutput:
    """shape (B, D); sixd (B, 22, 6); rotations (B, 22, 3, 3) (see the module docstring)."""

    shape: torch.Tensor
    sixd: torch.Tensor
    rotations: torch.Tensor


# --- backbone ------------------------------------------------------------------------------------

def _hf_backbone(cfg: BackboneConfig, image_size: int) -> nn.Module:
    """A randomly initialised transformers ViTModel (no pooler) or Dinov2Model."""
    common = dict(hidden_size=cfg.hidden_size, num_hidden_layers=cfg.num_layers,
                  num_attention_heads=cfg.num_heads, image_size=image_size,
                  patch_size=cfg.patch_size)
    if cfg.kind == "vit":
        return ViTModel(ViTConfig(intermediate_size=cfg.mlp_ratio * cfg.hidden_size, **common),
                        add_pooling_layer=False)
    return Dinov2Model(Dinov2Config(mlp_ratio=cfg.mlp_ratio, **common))


def resize_position_embeddings(embeddings: torch.Tensor, grid: int) -> torch.Tensor:
    """(1, 1 + g*g, D) class + patch position embeddings resized (bicubic) to a ``grid`` x ``grid``
    patch grid."""
    cls, patches = embeddings[:, :1], embeddings[:, 1:]
    old = int(round(patches.shape[1] ** 0.5))
    if old == grid:
        return embeddings
    image = patches.reshape(1, old, old, -1).permute(0, 3, 1, 2)
    image = F.interpolate(image.float(), size=(grid, grid), mode="bicubic", align_corners=False)
    return torch.cat([cls, image.permute(0, 2, 3, 1).reshape(1, grid * grid, -1).to(cls)], 1)


class TokenBackbone(nn.Module):
    """A transformers ViT or DINOv2 split into ``embed`` (pixels -> tokens, class token first)
    and ``encode`` (tokens -> final-layer-normed tokens), so the control stage can add Tz
    features between them. Input pixels already normalised, (B, 3, S, S)."""

    def __init__(self, cfg: BackboneConfig, image_size: int):
        super().__init__()
        self.cfg, self.image_size = cfg, image_size
        self.model = _hf_backbone(cfg, image_size)
        self.freeze_unused()

    def freeze_unused(self) -> None:
        """Freeze DINOv2's mask token: never used in the forward pass, and DDP needs it frozen."""
        mask_token = getattr(self.model.embeddings, "mask_token", None)
        if isinstance(mask_token, nn.Parameter):
            mask_token.requires_grad_(False)

    @property
    def width(self) -> int:
        return self.cfg.hidden_size

    def _layers(self) -> nn.ModuleList:
        return self.model.layers if hasattr(self.model, "layers") else self.model.encoder.layer

    def embed(self, pixels: torch.Tensor) -> torch.Tensor:
        """(B, 3, S, S) -> (B, 1 + N, D) patch + position embeddings."""
        if self.cfg.kind == "vit":
            return self.model.embeddings(pixels, interpolate_pos_encoding=True)
        return self.model.embeddings(pixels)

    def encode(self, tokens: torch.Tensor) -> torch.Tensor:
        """(B, T, D) embeddings -> (B, T, D) output tokens (transformer layers, final norm)."""
        for layer in self._layers():
            tokens = layer(tokens)
        return self.model.layernorm(tokens)

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.encode(self.embed(pixels))

    def load_pretrained(self, path: str) -> None:
        """Weights from a local Hugging Face folder of the same kind and size (CheckpointError
        otherwise); position embeddings resized to this backbone's grid."""
        cls = ViTModel if self.cfg.kind == "vit" else Dinov2Model
        try:
            theirs = cls.from_pretrained(path, local_files_only=True)
        except (OSError, ValueError) as error:
            raise CheckpointError(f"backbone.pretrained {path}: not a local {cls.__name__} "
                                  f"folder ({str(error).splitlines()[0]})") from None
        ours_cfg, their_cfg = self.model.config.to_dict(), theirs.config.to_dict()
        diffs = [f"{k}: ours {ours_cfg[k]!r}, theirs {their_cfg.get(k)!r}"
                 for k in CHECKED_PRETRAINED_KEYS if ours_cfg[k] != their_cfg.get(k)]
        if diffs:
            raise CheckpointError(f"backbone.pretrained {path} does not match model.backbone: "
                                  + "; ".join(diffs))
        state = {k: v for k, v in theirs.state_dict().items() if not k.startswith("pooler.")}
        key = "embeddings.position_embeddings"
        grid = self.image_size // self.cfg.patch_size
        state[key] = resize_position_embeddings(state[key], grid)
        self.model.load_state_dict(state, strict=True)


# --- regressor -----------------------------------------------------------------------------------

class PriorHead(nn.Module):
    """MLP on a feature vector (B, F) -> offsets of shape and 22 6D rotations from their prior
    (buffers, saved in checkpoints). The last layer starts near zero, so the first prediction
    is the prior."""

    def __init__(self, features: int, hidden: int, shape_dim: int, shape_prior: float):
        super().__init__()
        self.shape_dim = shape_dim
        self.mlp = nn.Sequential(nn.Linear(features, hidden), nn.GELU(), nn.Linear(hidden, hidden),
                                 nn.GELU(), nn.Linear(hidden, shape_dim + 6 * NUM_JOINTS))
        nn.init.normal_(self.mlp[-1].weight, std=1e-3)
        nn.init.zeros_(self.mlp[-1].bias)
        rotations = torch.eye(3).repeat(NUM_JOINTS, 1, 1)
        rotations[0] = torch.tensor(UPRIGHT_FACING_CAMERA)
        self.register_buffer("prior_6d", rotmat_to_6d(rotations))
        self.register_buffer("prior_shape", torch.full((shape_dim,), float(shape_prior)))

    def forward(self, features: torch.Tensor) -> PoseOutput:
        out = self.mlp(features).float()
        shape = self.prior_shape + out[:, :self.shape_dim]
        sixd = self.prior_6d + out[:, self.shape_dim:].reshape(-1, NUM_JOINTS, 6)
        return PoseOutput(shape, sixd, sixd_to_rotmat(sixd))


class PoseHead(PriorHead):
    """:class:`PriorHead` on [class token, mean patch token] of (B, 1 + N, D) tokens."""

    def __init__(self, width: int, hidden: int, shape_dim: int, shape_prior: float):
        super().__init__(2 * width, hidden, shape_dim, shape_prior)

    def forward(self, tokens: torch.Tensor) -> PoseOutput:
        return super().forward(torch.cat([tokens[:, 0], tokens[:, 1:].mean(1)], -1))


class PoseRegressor(nn.Module):
    """Backbone + head without Tz; ``forward(images, tz=None) -> PoseOutput`` (Tz is ignored,
    so every stage has the same call)."""

    def __init__(self, cfg: PoseModelConfig):
        super().__init__()
        if cfg.body_model is None or cfg.shape_dim is None:
            raise ValueError("model.body_model and model.shape_dim must be set (from the dataset)")
        self.cfg = cfg
        self.backbone = TokenBackbone(cfg.backbone, cfg.image_size)
        self.head = PoseHead(cfg.backbone.hidden_size, cfg.head_hidden, cfg.shape_dim,
                             SHAPE_PRIOR[cfg.body_model])
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def normalise(self, images: torch.Tensor) -> torch.Tensor:
        """[0, 1] RGB -> ImageNet-normalised pixels."""
        return (images - self.mean) / self.std

    def forward(self, images: torch.Tensor, tz: torch.Tensor | None = None) -> PoseOutput:
        return self.head(self.backbone(self.normalise(images)))


# --- ControlNet-style conditioning ---------------------------------------------------------------

class ZeroLinear(nn.Linear):
    """A linear layer whose weight and bias start at zero (ControlNet's zero convolution)."""

    def reset_parameters(self) -> None:
        nn.init.zeros_(self.weight)
        if self.bias is not None:
            nn.init.zeros_(self.bias)


class ZeroMLP(nn.Module):
    """Linear - GELU - ZeroLinear on tokens (B, T, D) -> (B, T, D); exactly 0 at initialisation."""

    def __init__(self, width: int, hidden: int):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), ZeroLinear(hidden, width))

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        return self.net(tokens)


def _mlp(width_in: int, hidden: int, width_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(width_in, hidden), nn.GELU(), nn.Linear(hidden, width_out))


class TzEncoder(nn.Module):
    """Tz (B,) metres -> (B, D) features: the sum of two MLPs, one on log Tz (the scale of the
    person in the image) and one on 1/Tz (the strength of the perspective)."""

    def __init__(self, width: int, hidden: int):
        super().__init__()
        self.log_depth = _mlp(1, hidden, width)
        self.inverse_depth = _mlp(1, hidden, width)

    def forward(self, tz: torch.Tensor) -> torch.Tensor:
        tz = tz.float().clamp_min(1e-3)[:, None]
        return self.log_depth(tz.log()) + self.inverse_depth(1.0 / tz)


class ControlPoseNet(nn.Module):
    """Frozen base + Tz-conditioned trainable backbone copy (see the module docstring);
    ``forward(images, tz) -> PoseOutput``. The base stays in eval mode and without gradients
    whatever ``train()`` is called with."""

    def __init__(self, base: PoseRegressor, cfg: PoseModelConfig):
        super().__init__()
        self.base = base.requires_grad_(False).eval()
        self.copy = copy.deepcopy(base.backbone).requires_grad_(True)
        self.copy.freeze_unused()
        width = base.backbone.width
        self.tz_encoder = TzEncoder(width, cfg.tz_hidden)
        self.zero_mlp = ZeroMLP(width, cfg.zero_mlp_hidden)

    def train(self, mode: bool = True) -> "ControlPoseNet":
        super().train(mode)
        self.base.eval()
        return self

    def forward(self, images: torch.Tensor, tz: torch.Tensor) -> PoseOutput:
        pixels = self.base.normalise(images)
        with torch.no_grad():
            base_tokens = self.base.backbone(pixels)
        conditioned = self.copy.embed(pixels) + self.tz_encoder(tz)[:, None]
        control = self.zero_mlp(self.copy.encode(conditioned))
        return self.base.head(base_tokens + control)
