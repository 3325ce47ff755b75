# tensorboard --logdir outputs/
tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  save_dir: ${paths.output_dir}/tensorboard
  name: null
  version: ""   # one folder per run: a resumed run's events continue beside its first ones
  default_hp_metric: false
