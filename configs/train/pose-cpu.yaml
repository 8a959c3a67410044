# F^pose on two CPU cores in under 30 minutes per stage: a 6-layer 128-wide ViT/16 from scratch
# on 128 px images (whole image, letterboxed). Base on far-study, then control on cpu-study:
#   blade train-pose --config pose-cpu --data out/far-study --out runs/pose-base
#   blade train-pose --config pose-cpu --data out/cpu-study --out runs/pose-control \
#       --set stage=control --set base_checkpoint=runs/pose-base/checkpoints/step_00003000.pt
# Measured (python -m benchmarks.bench_pose, OMP_NUM_THREADS=1, 2 shared cores): a base step
# ~0.23-0.32 s, a control step ~0.49 s (the body layer ~0.08 s of each), so 3,000 steps take
# ~16 min (base) and ~25 min (control). Run with OMP_NUM_THREADS=1: with two threads on busy
# cores the step was 4-5x slower. The vertex loss uses 2,048 of Anny's 13,718 vertices (it
# saves batch memory, not body-model time: Anny skins every vertex either way).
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
