# @package _global_
# Supervised pre-training on known-motion pairs of generated ultrasound-like textures (data=texture_motion,
# src/usflow/data/textures.py): no frame of any dataset and no simulator physics, the role of the thesis's
# FlyingChairs/KITTI start. Fine-tune afterwards, e.g.
#   python train.py experiment=uraft_distill model.net.pretrained=<this run>/checkpoints/last.ckpt
# data=synthetic_warps instead warps the train split's own frames (it did not transfer: docs/registration.md).
defaults:
  - override /data: texture_motion
  - override /model: uraft
  - override /loss: flow_supervised
task_name: uraft_pretrain
tags: [uraft, pretrain, textures]
optimized_metric: val/ssim
model:
  name: raft_pretrained
  optimizer:
    lr: 4.0e-4
  scheduler:
    max_lr: 4.0e-4
data:
  batch_size: 6
  train_crop: 128
trainer:
  max_steps: 3000
  max_epochs: -1
  val_check_interval: 500
  check_val_every_n_epoch: null
  gradient_clip_val: 1.0
callbacks:
  registration_figures:
    every_n_epochs: 1
