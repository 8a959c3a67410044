# F^pose on two CPU cores in under 30 minutes per stage: a 6-layer 128-wide ViT/16 from scratch
# on 128 px images (whole image, letterboxed). Base on far-study, then control on cpu-study:
#   blade train-pose --config pose-cpu --data out/far-study --out runs/pose-base
#   blade train-pose --config pose-cpu --data out/cpu-study --out runs/pose-control \
#       --set stage=control --set base_checkpoint=runs/pose-base/checkpoints/step_00003000.pt
# Steps: see README (measured step time); the vertex loss uses 2,048 of Anny's 13,718 vertices.
name: pose-cpu
seed: 0
steps: 3000
checkpoint_every: 500
keep_checkpoints: 2
log_every: 10
device: cpu
stage: base
tz_source: gt
model:
  backbone: {kind: vit, hidden_size: 128, num_layers: 6, num_heads: 4, mlp_ratio: 4}
  image_size: 128
  head_hidden: 256
  tz_hidden: 64
  zero_mlp_hidden: 128
data:
  batch_size: 16
  num_workers: 1
  shuffle_buffer: 64
  augment:
    enabled: false
optim:
  lr_backbone: 3.0e-4
  lr_head: 1.0e-3
  weight_decay: 0.01
  warmup_steps: 200
  min_lr_ratio: 0.05
  grad_clip: 1.0
loss:
  vertex_subset: 2048
