# @package _global_
# python train.py -m hparams_search=farneback_grid : grid over Farneback's window and pyramid,
# each run scored by the validation SSIM (optimized_metric).
defaults:
  - override /model: farneback
train: true
test: false
hydra:
  sweeper:
    params:
      model.net.winsize: 11,21,31
      model.net.levels: 3,5
