# Tests only: a 2-layer 32-wide ViT/16 on 32 px letterboxed images, a few steps, one process.
name: pose-tiny
seed: 0
steps: 4
checkpoint_every: 2
keep_checkpoints: 5
log_every: 1
device: cpu
stage: base
model:
  backbone: {kind: vit, hidden_size: 32, num_layers: 2, num_heads: 2, mlp_ratio: 2}
  image_size: 32
  head_hidden: 32
  tz_hidden: 16
  zero_mlp_hidden: 32
data:
  batch_size: 2
  num_workers: 0
  shuffle_buffer: 4
optim:
  lr_backbone: 1.0e-3
  lr_head: 3.0e-3
  warmup_steps: 0
  min_lr_ratio: 1.0
loss:
  vertex_subset: 256
