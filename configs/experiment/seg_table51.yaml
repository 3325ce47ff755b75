# @package _global_
# Thesis Table 5.1: one U-Net per training set and seed, the same number of steps for every set.
# python train.py -m experiment=seg_table51 data.train_set=d2,d10,d2_d10,d2_d10_kconst,d2_d10_kvar,d2_d10_elastic seed=0,1,2
# (resumable: recipe=seg_table51 with a fixed hydra.sweep.dir, configs/recipes/seg_table51.yaml)
# then python eval.py task=segmentation segmentation.runs=<the multirun folder> (docs/segmentation.md)
defaults:
  - override /model: unet
  - override /data: paired_segmentation
  - override /callbacks: segmentation
  - override /loss: none
recipe: null
trainer:
  max_steps: 600
  max_epochs: -1
  val_check_interval: 100      # steps; every set validates equally often whatever its size
  check_val_every_n_epoch: null
optimized_metric: val/vessel_iou
tags: [unet, segmentation, table51]
