# @package _global_
# U-RAFT on the phantom default: python train.py experiment=uraft_phantom loss=fa_cyclic
# (sweep: python train.py -m experiment=uraft_phantom loss=us,cyclic,fa_cyclic). CPU-sized:
# raft_small from scratch, random 128 px training crops, evaluated on whole 256 px pairs.
defaults:
  - override /model: uraft
  - override /loss: fa_cyclic
task_name: uraft_phantom
tags: [uraft, phantom]
optimized_metric: val/ssim
data:
  batch_size: 4
  train_crop: 128
trainer:
  max_steps: 400
  max_epochs: -1
  val_check_interval: 100
  check_val_every_n_epoch: null
  gradient_clip_val: 1.0
model:
  optimizer:
    lr: 4.0e-4
  scheduler:
    max_lr: 4.0e-4
loss:
  blur_sigmas: [2.0, 4.0]   # capture range for training from scratch (src/usflow/losses/registration.py)
callbacks:
  registration_figures:
    every_n_epochs: 1
