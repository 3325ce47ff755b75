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
  max_steps: 1000
  max_epochs: -1
  val_check_interval: 250
  check_val_every_n_epoch: null
  gradient_clip_val: 1.0
model:
  net:
    num_iters: 8
callbacks:
  registration_figures:
    every_n_epochs: 1
