# python generate.py dataset=palpation|scanning out_dir=DIR n_sequences=N image_size=256 seed=S
defaults:
  - _self_
  - dataset: palpation
  - paths: default
  - hydra: default

task_name: generate
out_dir: ???        # a new (or empty) folder; an existing dataset is never overwritten
n_sequences: 25
image_size: 256
seed: 0
splits: {train: 0.7, val: 0.1, test: 0.2}
