# @package _global_
# Stage 1 of U-RAFT without downloadable weights: supervised pre-training on synthetic warps of the
# train split's frames (no ground truth of the phantom is used). Stage 2 fine-tunes unsupervised:
#   python train.py experiment=uraft_phantom loss=us model.net.pretrained=<this run>/checkpoints/last.ckpt
# (make uraft runs both stages and the evaluation; docs/registration.md).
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
