# The 2D-joint heatmap network on two CPU cores: a small U-Net from scratch on 96 px person
# crops of the rendered shards, 22 heatmaps at stride 4:
#   blade train-keypoints --config keypoints-cpu --data data/cpu-study --out runs/keypoints
name: keypoints-cpu
seed: 0
steps: 3000
checkpoint_every: 500
keep_checkpoints: 2
log_every: 25
device: cpu
model: {width: 16, crop_size: 96, stride: 4}
data:
  batch_size: 32
  num_workers: 1
  shuffle_buffer: 256
  bbox_scale: 1.25
  sigma: 1.5
  crop_jitter: {enabled: true, scale: 0.15, shift: 0.05, flip: 0.5}
  augment: {enabled: true}
optim: {lr: 2.0e-3, weight_decay: 1.0e-4, warmup_steps: 200, min_lr_ratio: 0.02, grad_clip: 5.0}
