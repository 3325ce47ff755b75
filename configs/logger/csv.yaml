csv:
  _target_: usflow.tasks.csv_log.AppendingCSVLogger
  save_dir: ${paths.output_dir}
  name: csv
  version: ""   # one folder per run: a resumed run appends to its metrics.csv
