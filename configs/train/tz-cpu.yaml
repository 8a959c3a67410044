# F^Tz on two CPU cores in under 30 minutes: a 6-layer 96-wide ViT/14 trained from scratch on
# 112 px crops (benchmarks/bench_tz.py measures the throughput this budget assumes).
name: tz-cpu
seed: 0
steps: 2400
checkpoint_every: 500
keep_checkpoints: 2
log_every: 10
device: cpu
model:
  hidden_size: 96
  num_layers: 6
  num_heads: 3
  mlp_ratio: 4
  out_indices: [2, 3, 5, 6]
  neck_hidden_sizes: [24, 48, 96, 96]
  fusion_hidden_size: 32
  backbone_image_size: 112
  interface_channels: 64
  decoder_layers: 2
  decoder_heads: 4
  decoder_ffn: 128
  max_depth: 10.0
  init_tz: 1.0
  pretrained: null
data:
  crop_size: 112
  bbox_scale: 1.25
  batch_size: 16
  num_workers: 1
  shuffle_buffer: 64
optim:
  lr_backbone: 3.0e-4
  lr_head: 1.0e-3
  weight_decay: 0.01
  warmup_steps: 200
  min_lr_ratio: 0.05
  grad_clip: 1.0
