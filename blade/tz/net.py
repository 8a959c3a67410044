"""F^Tz: pelvis depth from a person crop (BLADE, Sec. 3).

Depth Anything V2 backbone (DINOv2) + DPT neck, built by transformers from a config; the finest
fused neck feature map (stride 14/8 of the input, the map the DAv2 depth head would read) goes
through a conv interface (two stride-2 conv-BN-ReLU blocks), is flattened with a 2-D sine
positional encoding, and one learned query reads it in a transformer decoder. A linear layer
and a sigmoid give Tz in (0, max_depth) metres.

Input: RGB crops (B, 3, S, S), values in [0, 1], S a multiple of 14; ImageNet normalisation
happens inside. Output: Tz (B,) in metres.
"""
from __future__ import annotations

import math

import torch
from torch import nn
from transformers import DepthAnythingConfig, DepthAnythingForDepthEstimation, Dinov2Config

from bedlamcc.errors import CheckpointError
from blade.data.crops import IMAGENET_MEAN, IMAGENET_STD  # noqa: F401  (re-exported: F^pose's too)
from blade.tz.config import PATCH_SIZE, TzModelConfig
from blade.tz.pretrained import read_pretrained

OUTPUT_MARGIN = 1e-4  # keeps sigmoid × max_depth strictly inside (0, max_depth) in float32
CHECKED_CONFIG_KEYS = ("hidden_size", "num_hidden_layers", "num_attention_heads", "out_indices")


def depth_anything_config(cfg: TzModelConfig) -> DepthAnythingConfig:
    """The transformers config of the DAv2 part (DINOv2 backbone + DPT neck) for ``cfg``."""
    backbone = Dinov2Config(hidden_size=cfg.hidden_size, num_hidden_layers=cfg.num_layers,
                            num_attention_heads=cfg.num_heads, mlp_ratio=cfg.mlp_ratio,
                            image_size=cfg.backbone_image_size, patch_size=PATCH_SIZE,
                            out_indices=list(cfg.out_indices), reshape_hidden_states=False,
                            apply_layernorm=True)
    return DepthAnythingConfig(backbone_config=backbone, patch_size=PATCH_SIZE,
                               reassemble_hidden_size=cfg.hidden_size,
                               neck_hidden_sizes=list(cfg.neck_hidden_sizes),
                               fusion_hidden_size=cfg.fusion_hidden_size)


def conv_bn_relu(in_channels: int, out_channels: int) -> nn.Sequential:
    """3x3 stride-2 convolution, batch norm, ReLU (halves the resolution)."""
    return nn.Sequential(nn.Conv2d(in_channels, out_channels, 3, stride=2, padding=1, bias=False),
                         nn.BatchNorm2d(out_channels), nn.ReLU(inplace=True))


def sine_positions(height: int, width: int, channels: int, device: torch.device) -> torch.Tensor:
    """2-D sine/cosine encoding (height*width, channels): channels/2 for y then x, row-major."""
    quarter = channels // 4
    freqs = torch.exp(-math.log(10000.0) * torch.arange(quarter, device=device) / quarter)
    ys = torch.arange(height, device=device, dtype=torch.float32)[:, None] * freqs
    xs = torch.arange(width, device=device, dtype=torch.float32)[:, None] * freqs
    y_enc = torch.cat([ys.sin(), ys.cos()], dim=1)[:, None, :].expand(height, width, -1)
    x_enc = torch.cat([xs.sin(), xs.cos()], dim=1)[None, :, :].expand(height, width, -1)
    return torch.cat([y_enc, x_enc], dim=2).reshape(height * width, channels)


class TzNet(nn.Module):
    """Pelvis-depth regressor; ``forward(images) -> Tz`` (B,) metres in (0, max_depth)."""

    def __init__(self, cfg: TzModelConfig):
        super().__init__()
        self.cfg = cfg
        depth_anything = DepthAnythingForDepthEstimation(depth_anything_config(cfg))
        self.backbone = depth_anything.backbone  # the DAv2 depth head is not used
        self.neck = depth_anything.neck
        width = cfg.interface_channels
        self.interface = nn.Sequential(conv_bn_relu(cfg.fusion_hidden_size, width), conv_bn_relu(width, width))
        layer = nn.TransformerDecoderLayer(width, cfg.decoder_heads, cfg.decoder_ffn, dropout=0.0,
                                           batch_first=True, norm_first=True)
        self.decoder = nn.TransformerDecoder(layer, cfg.decoder_layers, norm=nn.LayerNorm(width))
        self.query = nn.Parameter(torch.randn(1, 1, width) * 0.02)
        self.output = nn.Linear(width, 1)
        self._init_output(cfg.init_tz / cfg.max_depth)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        # never used in the forward pass (kept for checkpoint compatibility); DDP needs them frozen
        self.backbone.embeddings.mask_token.requires_grad_(False)
        self.neck.fusion_stage.layers[0].residual_layer1.requires_grad_(False)  # coarsest level has no skip input
        if cfg.freeze_backbone:
            self.backbone.requires_grad_(False)

    def _init_output(self, fraction: float) -> None:
        """Small weights and a bias so that the initial output is ``fraction`` × max_depth."""
        nn.init.normal_(self.output.weight, std=1e-3)
        inner = (fraction - OUTPUT_MARGIN) / (1 - 2 * OUTPUT_MARGIN)
        nn.init.constant_(self.output.bias, math.log(inner / (1 - inner)))

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Finest fused DPT neck map (B, fusion_hidden_size, h, w) of [0, 1] RGB images."""
        pixels = (images - self.mean) / self.std
        tokens = self.backbone(pixels).feature_maps
        patches_h, patches_w = images.shape[2] // PATCH_SIZE, images.shape[3] // PATCH_SIZE
        return self.neck(list(tokens), patches_h, patches_w)[-1]

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        feats = self.interface(self.features(images))
        batch, channels, height, width = feats.shape
        memory = feats.flatten(2).transpose(1, 2) + sine_positions(height, width, channels, feats.device)
        decoded = self.decoder(self.query.expand(batch, -1, -1), memory)
        logit = self.output(decoded[:, 0]).squeeze(1)
        unit = OUTPUT_MARGIN + (1 - 2 * OUTPUT_MARGIN) * torch.sigmoid(logit.float())
        return unit * self.cfg.max_depth

    def depth_anything_state(self) -> dict[str, torch.Tensor]:
        """Backbone + neck parameters in transformers' DepthAnythingForDepthEstimation names."""
        return {f"{part}.{k}": v for part in ("backbone", "neck")
                for k, v in getattr(self, part).state_dict().items()}

    def load_depth_anything(self, state: dict[str, torch.Tensor]) -> None:
        """Load backbone + neck from a DAv2 state dict (transformers names); ``head.*`` is ignored.

        Every backbone and neck tensor must be present with the right shape (raises otherwise)."""
        for part in ("backbone", "neck"):
            prefix = f"{part}."
            sub = {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}
            getattr(self, part).load_state_dict(sub, strict=True)
        unused = sorted(k for k in state if not k.startswith(("backbone.", "neck.", "head.")))
        if unused:
            raise CheckpointError(f"unexpected Depth Anything keys: {unused[:5]}")

    def load_pretrained(self, path: str) -> None:
        """Load DAv2 weights from a local HF directory or official .pth (see dav2_weights)."""
        state, config = read_pretrained(path)
        if config is not None:
            self._check_backbone_config(config["backbone_config"], path)
        self.load_depth_anything(state)

    def _check_backbone_config(self, theirs: dict, path: str) -> None:
        ours = self.backbone.config.to_dict()
        diffs = [f"{k}: ours {ours[k]!r}, {path} {theirs.get(k)!r}" for k in CHECKED_CONFIG_KEYS
                 if ours[k] != theirs.get(k)]
        if diffs:
            raise CheckpointError("pretrained model does not match model config: " + "; ".join(diffs))


def build_tz_net(cfg: TzModelConfig, load_weights: bool = True) -> TzNet:
    """TzNet for ``cfg``; loads ``cfg.pretrained`` when set and ``load_weights``."""
    model = TzNet(cfg)
    if load_weights and cfg.pretrained:
        model.load_pretrained(cfg.pretrained)
    return model
