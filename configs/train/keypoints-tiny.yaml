# The heatmap network at test size.
name: keypoints-tiny
seed: 0
steps: 2
checkpoint_every: 2
log_every: 1
device: cpu
model: {width: 4, crop_size: 32, stride: 4}
data: {batch_size: 2, num_workers: 0, shuffle_buffer: 4}
optim: {lr: 1.0e-3, warmup_steps: 1}
