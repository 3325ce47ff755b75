# python eval.py task=registration [data.root=DIR] [ckpt_path=...]
defaults:
  - _self_
  - data: palpation_pairs
  - model@methods.farneback: farneback
  - model@methods.dis: dis
  - model@methods.identity: identity
  - loss: none
  - trainer: cpu
  - logger: csv
  - callbacks: eval
  - paths: default
  - hydra: default
  - debug: null

task_name: eval
task: registration   # which experiment's table to write
ckpt_path: null      # a trained model's checkpoint (learned methods)
seed: 12345
