# F^Tz as in the paper: Depth Anything V2 Small (ViT-S/14) on 518 px person crops.
# Set model.pretrained to a local DAv2 checkpoint (official depth_anything_v2_vits.pth or a
# Hugging Face model directory), e.g. --set model.pretrained=~/models/depth_anything_v2_vits.pth
name: tz-vits
seed: 0
steps: 60000
checkpoint_every: 2000
keep_checkpoints: 3
log_every: 20
device: auto
precision: bf16
model:
  hidden_size: 384
  num_layers: 12
  num_heads: 6
  mlp_ratio: 4
  out_indices: [3, 6, 9, 12]
  neck_hidden_sizes: [48, 96, 192, 384]
  fusion_hidden_size: 64
  backbone_image_size: 518
  interface_channels: 128
  decoder_layers: 2
  decoder_heads: 4
  decoder_ffn: 512
  max_depth: 10.0
  init_tz: 1.0
  pretrained: null
  freeze_backbone: false
data:
  crop_size: 518
  bbox_scale: 1.25
  batch_size: 16          # per GPU
  num_workers: 8
  shuffle_buffer: 128
  train_split: train
optim:
  lr_backbone: 5.0e-6
  lr_head: 5.0e-5
  weight_decay: 0.01
  warmup_steps: 1000
  min_lr_ratio: 0.05
  grad_clip: 1.0
