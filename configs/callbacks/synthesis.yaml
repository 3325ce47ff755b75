# Phy-UGen: checkpoints by the validation SSIM of the generated frames (no ground truth needed), the latest one,
# the learning rate and an early estimate of the run's length. Image panels go to TensorBoard from the task itself.
defaults:
  - default
  - _self_
registration_figures: null
