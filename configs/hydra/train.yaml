# train.py: a new run folder per run; ckpt_path=last (or a checkpoint of a run folder) resumes that run in its
# own folder, keeping its first config record (usflow.cli.run_folders).
defaults:
  - default
run:
  dir: ${usflow.run_dir:${ckpt_path},${paths.log_dir}/${task_name}/runs,${now:%Y-%m-%d_%H-%M-%S}}
output_subdir: ${usflow.hydra_subdir:${ckpt_path},${now:%Y-%m-%d_%H-%M-%S}}
callbacks:      # a multirun's jobs by optimized_metric, best first: <sweep dir>/sweep_summary.md
  sweep_summary:
    _target_: usflow.cli.sweep_summary.SweepSummary
