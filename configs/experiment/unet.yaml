# @package _global_
# U-Net vessel segmentation on the palpation frames and their masks (thesis Section 5.3.2): what
# `python train.py model=unet` runs. Checkpoints by val/vessel_iou; images resampled to 128 px.
defaults:
  - override /model: unet
  - override /data: segmentation
  - override /callbacks: segmentation
  - override /loss: none
data:
  image_size: 128
  batch_size: 8
trainer:
  max_steps: 600           # about 11 epochs of the phantom default's 441 training frames at batch 8
  max_epochs: -1
  check_val_every_n_epoch: 1
optimized_metric: val/vessel_iou
tags: [unet, segmentation]
