# @package _global_
# A few batches per stage
defaults:
  - default
trainer:
  limit_train_batches: 3
  limit_val_batches: 2
  limit_test_batches: 2
