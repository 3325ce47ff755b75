# python generate.py dataset=palpation|scanning|respiratory|needle out_dir=DIR [n_sequences=N] [image_size=256] [seed=S]
#   train and val splits of data seed S (n_sequences ≥ one per split); for a test split of your own:
#   'splits={train: 0.7, val: 0.1, test: 0.2}'
# python generate.py dataset=palpation|scanning|respiratory|needle out_dir=DIR fresh_test=true [n_locations=24] [image_size=256]
#   the fresh test set: a single test split of reserved locations, the same for every seed (seed is not used)
# python generate.py dataset=synthetic_kconst|synthetic_kvar out_dir=DIR [source=DIR] [checkpoint=PHYUGEN.ckpt]
#   synthetic images and masks at new forces from every 2 N / 10 N pair of the source (configs/dataset/synthetic_*.yaml)
defaults:
  - _self_
  - dataset: palpation
  - paths: default
  - hydra: default

task_name: generate
out_dir: ???        # a new (or empty) folder; an existing dataset is never overwritten
fresh_test: false   # true: write the fresh test set instead (n_locations, image_size, dataset)
n_sequences: 30
image_size: 256
seed: 0             # data seed: sequence i is simulator seed seed * 100003 + i
splits: {train: 0.7, val: 0.3}
n_locations: 24     # fresh_test=true: how many reserved locations
workers: 1          # processes simulating locations side by side (the files are the same for any number)
source: null        # dataset=synthetic_*: the source dataset (null: the phantom default of data seed 0, simulated if absent)
checkpoint: null    # dataset=synthetic_kvar: the trained Phy-UGen
