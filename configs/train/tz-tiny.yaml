# Tests only: a 4-layer 32-wide ViT on 56 px crops, a few steps, single process.
name: tz-tiny
seed: 0
steps: 4
checkpoint_every: 2
keep_checkpoints: 5
log_every: 1
device: cpu
model:
  hidden_size: 32
  num_layers: 4
  num_heads: 2
  mlp_ratio: 2
  out_indices: [1, 2, 3, 4]
  neck_hidden_sizes: [8, 16, 32, 32]
  fusion_hidden_size: 16
  backbone_image_size: 56
  interface_channels: 16
  decoder_layers: 1
  decoder_heads: 2
  decoder_ffn: 32
data:
  crop_size: 56
  batch_size: 4
  num_workers: 0
  shuffle_buffer: 8
optim:
  lr_backbone: 1.0e-3
  lr_head: 3.0e-3
  warmup_steps: 0
  min_lr_ratio: 1.0
