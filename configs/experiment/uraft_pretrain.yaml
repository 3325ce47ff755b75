# @package _global_
# Supervised pre-training on synthetic warps of the train split's frames (images only: no ground truth
# of the phantom is used), a stand-in for the thesis's KITTI weights; fine-tune afterwards with
#   python train.py experiment=uraft_finetune model.net.pretrained=<this run>/checkpoints/last.ckpt   (or best.ckpt)
# On the phantom it did not transfer within a CPU budget (docs/registration.md).
defaults:
  - override /data: synthetic_warps
  - override /model: uraft
  - override /loss: flow_supervised
task_name: uraft_pretrain
tags: [uraft, pretrain, synthetic_warps]
optimized_metric: val/ssim
model:
  name: raft_pretrained
  net:
    num_iters: 6
  optimizer:
    lr: 4.0e-4
  scheduler:
    max_lr: 4.0e-4
data:
  batch_size: 4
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
