# @package _global_
# No training loss: for models without trainable parameters (classical baselines).
loss: null
