# The lifter (F^pose on 2D joints) on two CPU cores: a 3-block 512-wide residual MLP, trained on
# bodies and cameras drawn from the `paper` generator's samplers (no rendering), 2D joints
# corrupted as detectors err. Base without Tz, then the Tz-conditioned control stage:
#   blade train-lifter --config lifter-cpu --out runs/lifter-base
#   blade train-lifter --config lifter-cpu --out runs/lifter-control \
#       --set stage=control --set base_checkpoint=runs/lifter-base/checkpoints/step_00006000.pt
name: lifter-cpu
seed: 0
steps: 6000
checkpoint_every: 1000
keep_checkpoints: 2
log_every: 25
device: cpu
stage: base
tz_source: gt
model: {width: 512, blocks: 3, dropout: 0.0, tz_hidden: 128}
data:
  dataset: paper
  pool_size: 16384
  pool_seed: 1000
  batch_size: 64
  num_workers: 1
  shuffle_buffer: 1024
  noise: {jitter: 0.06, drop: 0.25, limb_drop: 0.15, outlier: 0.2, outlier_size: 0.3}   # as the heatmap network errs
optim: {lr: 1.0e-3, weight_decay: 0.01, warmup_steps: 200, min_lr_ratio: 0.02, grad_clip: 1.0}
loss: {w_shape: 1.0, w_pose: 1.0, w_joints: 5.0, w_vertices: 5.0, w_reproject: 1.0, vertex_subset: 1024}
