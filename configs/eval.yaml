# python eval.py task=registration [data.root=DIR] [ckpt_path=...]
defaults:
  - data: palpation_pairs
  - model@methods.identity: identity
  - model@methods.mean_field: mean_field   # the image-blind prior, fitted on the train split
  - model@methods.farneback: farneback
  - model@methods.farneback_by_epe: farneback
  - model@methods.farneback_by_criterion: farneback
  - model@methods.dis: dis
  - model@methods.dis_by_epe: dis
  - model@methods.dis_by_criterion: dis
  - model@methods.demons: demons
  - model@methods.demons_by_epe: demons
  - model@methods.demons_by_criterion: demons
  - model@methods.classical_chain_by_epe: classical_chain
  - model@methods.classical_chain_by_criterion: classical_chain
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
rows: null   # the configured methods to run, e.g. [identity,dis_by_epe] (null: all); checkpoints are always added
compare_to: dis_by_epe   # <task>_differences.md: each method's EPE minus this method's, over locations (null: none)
data:
  feature_radius: 8   # SIFT maps for the F-SSIM column
# Each tuned family at its defaults and at the settings bench/tune_baselines.py chose on the validation
# locations (2 N → 10 N), by ground-truth EPE and by the unsupervised criterion (usflow.eval.criteria);
# docs/registration.md has the commands and the validation tables.
methods:
  farneback_by_epe: {name: farneback_by_epe, net: {levels: 3, winsize: 21, poly_n: 7}}
  farneback_by_criterion: {name: farneback_by_criterion, net: {levels: 3, winsize: 21, poly_n: 7}}
  dis_by_epe: {name: dis_by_epe, net: {finest_scale: 0, variational_alpha: 80.0, variational_iterations: 20}}
  dis_by_criterion: {name: dis_by_criterion, net: {finest_scale: 0, variational_alpha: 10.0, variational_iterations: 20}}
  demons_by_epe: {name: demons_by_epe, net: {variant: symmetric, iterations: 200, smoothing_sigma: 3.0}}
  demons_by_criterion: {name: demons_by_criterion, net: {variant: symmetric, iterations: 200, smoothing_sigma: 1.0}}
  classical_chain_by_epe:
    name: classical_chain_by_epe
    net:
      stages:
        - {_target_: usflow.baselines.DISRegistrar, preset: medium}
        - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: 0, variational_alpha: 40.0}
        - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 20.0, delta: 5.0, gamma: 10.0, iterations: 5}
  classical_chain_by_criterion:
    name: classical_chain_by_criterion
    net:
      stages:
        - {_target_: usflow.baselines.DISRegistrar, preset: medium}
        - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: 0, variational_alpha: 10.0}
        - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 5.0, delta: 5.0, gamma: 10.0, iterations: 5}
