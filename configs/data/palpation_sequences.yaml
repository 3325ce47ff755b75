# Force-ordered windows of palpation frames for Phy-UGen (thesis: train 2-10 N, validate 10-22 N).
defaults:
  - _phantom_default
  - /dataset@default_dataset: palpation
  - _self_
_target_: usflow.data.datamodules.ForceSequenceDataModule
train_window: {length: 6, stride: 1, force_max_n: 10.5}
eval_window: {length: 6, stride: 1, force_min_n: 9.5}
