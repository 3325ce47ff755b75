# @package _global_
# Phy-UGen's training on the palpation sequences (thesis Section 5.2.1): what `python train.py model=phyugen` runs.
# Checkpoints by val/ssim: SSIM of the frames generated from each validation location's 2 N / 10 N pair.
defaults:
  - override /model: phyugen
  - override /data: palpation_sequences
  - override /callbacks: synthesis
  - override /loss: none
trainer:
  max_steps: 900           # 150 epochs of the phantom default's 21 training windows at batch 4
  max_epochs: -1
  check_val_every_n_epoch: 10
  gradient_clip_val: 1.0
optimized_metric: val/ssim
tags: [phyugen]
