# @package _global_
# One batch of train / val / test: python train.py debug=fdr
defaults:
  - default
trainer:
  fast_dev_run: true
