# F^pose as in the paper, on GPUs: a ViT-B/16-sized backbone on the whole image letterboxed to
# 448 px, bf16. Three runs (each resumes its own --out folder):
#   blade train-pose --config pose-vitb --data FAR --out runs/pose-base
#       [--set model.backbone.pretrained=~/models/vit-base-patch16-224]   (a local HF folder)
#   blade train-pose --config pose-vitb --data CLOSE --out runs/pose-control \
#       --set stage=control --set base_checkpoint=runs/pose-base/checkpoints/step_00100000.pt \
#       [--set tz_source=noisy:0.05 | --set tz_source=runs/tz/checkpoints/step_00060000.pt]
#   (stage=finetune instead of control: the whole base fine-tuned on close range without Tz)
name: pose-vitb
seed: 0
steps: 100000
checkpoint_every: 2000
keep_checkpoints: 3
log_every: 20
device: auto
precision: bf16
stage: base
tz_source: gt
model:
  backbone: {kind: vit, hidden_size: 768, num_layers: 12, num_heads: 12, mlp_ratio: 4, pretrained: null}
  image_size: 448
  head_hidden: 1024
  tz_hidden: 256
  zero_mlp_hidden: 768
data:
  batch_size: 16          # per GPU
  num_workers: 8
  shuffle_buffer: 256
  augment:
    enabled: true
optim:
  lr_backbone: 1.0e-5
  lr_head: 1.0e-4
  weight_decay: 0.01
  warmup_steps: 1000
  min_lr_ratio: 0.05
  grad_clip: 1.0
loss:
  w_shape: 1.0
  w_pose: 1.0
  w_joints: 5.0
  w_vertices: 5.0
  vertex_subset: null
