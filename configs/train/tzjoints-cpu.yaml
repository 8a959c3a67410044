# Tz from the 2D joints' layout (no image, no intrinsics) on two CPU cores: a 3-block 256-wide
# residual MLP, trained on bodies and cameras drawn from the generator's samplers (no
# rendering), 2D joints corrupted as the heatmap network errs:
#   blade train-tz-joints --config tzjoints-cpu --out runs/tzjoints
name: tzjoints-cpu
seed: 0
steps: 3000
checkpoint_every: 500
keep_checkpoints: 2
log_every: 25
device: cpu
model: {width: 256, blocks: 3, dropout: 0.0}
data:
  dataset: cpu-study
  pool_size: 16384
  pool_seed: 1000
  batch_size: 64
  num_workers: 1
  shuffle_buffer: 1024
  noise: {jitter: 0.06, drop: 0.25, limb_drop: 0.15, outlier: 0.2, outlier_size: 0.3, frame: 0.3}   # as the heatmap network errs, and portraits
optim: {lr: 1.0e-3, weight_decay: 0.01, warmup_steps: 150, min_lr_ratio: 0.02, grad_clip: 1.0}
