# checkpoints/best.ckpt: the best validation ${optimized_metric} so far (val/ssim: no ground truth needed);
# checkpoints/last.ckpt: the latest validation, whatever its score (Lightning's save_last only follows best saves).
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: ${optimized_metric}
  mode: max
  save_last: false
  enable_version_counter: false
latest_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  enable_version_counter: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
registration_figures:
  _target_: usflow.tasks.callbacks.RegistrationFigures
  n_pairs: 2
time_estimate:   # logs, after a few steps, how long the run will take on this machine
  _target_: usflow.tasks.callbacks.TrainingTimeEstimate
  after_steps: 5
