# @package _global_
# python train.py -m experiment=uraft_phantom hparams_search=uraft_optuna : Optuna (TPE) over U-RAFT's peak learning
# rate and the loss's MS-SSIM weight beta, each trial scored by the validation SSIM that train() returns
# (optimized_metric: no ground truth needed). The hydra-optuna-sweeper plugin: pip install -e '.[cluster]'.
# Trials, best first: <sweep dir>/sweep_summary.md; Optuna's own record: <sweep dir>/optimization_results.yaml.
defaults:
  - override /hydra/sweeper: optuna
optimized_metric: val/ssim
optimized_mode: max
test: false
hydra:
  sweeper:
    direction: maximize
    study_name: uraft_optuna
    n_trials: 20
    n_jobs: 1
    sampler:
      seed: 0
    params:
      model.scheduler.max_lr: tag(log, interval(5e-5, 1e-3))
      loss.beta: interval(0.5, 0.95)
