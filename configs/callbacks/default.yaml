# checkpoints/best.ckpt: the best validation ${optimized_metric} so far (val/ssim: no ground truth needed);
# checkpoints/last.ckpt: the run's latest consistent state (resume: python train.py ... ckpt_path=last).
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: ${optimized_metric}
  mode: ${optimized_mode}
  save_last: false
  enable_version_counter: false
latest_checkpoint:   # checkpoints/last.ckpt: after every validation, every few minutes, at the end, on Ctrl-C / SIGTERM
  _target_: usflow.tasks.checkpointing.LatestCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  every_minutes: 5
  every_n_steps: null
resume_state:        # the random generators and the data's place, saved with every checkpoint: a resumed run is exact
  _target_: usflow.tasks.checkpointing.ResumeState
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
registration_figures:
  _target_: usflow.tasks.callbacks.RegistrationFigures
  n_pairs: 2
time_estimate:   # logs, after a few steps, how long the run will take on this machine
  _target_: usflow.tasks.callbacks.TrainingTimeEstimate
  after_steps: 5
