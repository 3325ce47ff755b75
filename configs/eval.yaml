# python eval.py task=registration [data.root=DIR] [ckpt_path=...]
defaults:
  - data: palpation_pairs
  - model@methods.farneback: farneback
  - model@methods.dis: dis
  - model@methods.dis_full_resolution: dis   # the best DIS on validation (bench/tune_baselines.py)
  - model@methods.demons: demons
  - model@methods.identity: identity
  - model@methods.mean_field: mean_field   # the image-blind prior, fitted on the train split
  - model@methods.classical_chain: classical_chain
  - loss: none
  - trainer: cpu
  - logger: csv
  - callbacks: eval
  - paths: default
  - hydra: default
  - debug: null
  - _self_   # last: the values below override the groups'

task_name: eval
task: registration   # which experiment's table to write
ckpt_path: null      # trained U-RAFT checkpoint(s): a path or [a.ckpt, b.ckpt]; each adds a row per pair set
ckpt_num_iters: null   # RAFT update iterations at test; null = as trained (more did not help on the phantom)
seed: 12345
compare_to: dis_full_resolution   # <task>_differences.md: each method's EPE minus this method's, over locations (null: none)
data:
  feature_radius: 8   # SIFT maps for the F-SSIM column
methods:
  dis_full_resolution: {name: dis_full_resolution, net: {finest_scale: 0}}
