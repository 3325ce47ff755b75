# python train.py [model=...] [loss=...] [data.root=DIR] [experiment=...] [-m ...]
defaults:
  - _self_
  - data: palpation_pairs
  - model: farneback
  - loss: none
  - trainer: cpu
  - logger: tensorboard
  - callbacks: default
  - paths: default
  - hydra: train
  - experiment: null
  - hparams_search: null
  - debug: null

task_name: train
tags: [dev]
train: true        # fit (skipped, with a log line, for models without trainable parameters)
test: true         # test on the test split's pair sets; writes results.md / results.csv and figures
ckpt_path: null    # resume: last (this task's newest run, in its own folder) or a .ckpt (usflow.cli.run_folders)
recipe: auto       # auto: model=uraft without an experiment runs configs/recipes/uraft.yaml (pre-training, then
                   # fine-tuning); a name: configs/recipes/<name>.yaml; a path to a .yaml recipe; null: this one job
seed: 12345
optimized_metric: val/ssim   # returned to Hydra sweepers
optimized_mode: max          # which end of optimized_metric is best (checkpoints, sweep summaries)
