# U-Net segmentation: checkpoints by the validation vessel IoU, the latest one, the learning rate and an early
# estimate of the run's length. The image panel goes to TensorBoard from the task itself.
defaults:
  - default
  - _self_
registration_figures: null
