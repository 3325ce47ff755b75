# Registration pairs from scanning sequences (constant force, moving probe): frame 0 vs every later frame.
defaults:
  - _phantom_default
  - /dataset@default_dataset: scanning
  - _self_
_target_: usflow.data.datamodules.RegistrationDataModule
feature_radius: null   # px; SIFT feature maps for loss=fa_cyclic (set by that loss config)
train_crop: null       # px; random square training crops (RAFT trains faster on crops)
train_pairs: {reference_force_n: 8.0, deformed_force_n: [0.0, 1000.0], tolerance_n: 0.5}
val_pairs: {reference_force_n: 8.0, deformed_force_n: [0.0, 1000.0], tolerance_n: 0.5}
test_pair_sets:
  scanning_8N: {reference_force_n: 8.0, deformed_force_n: [0.0, 1000.0], tolerance_n: 0.5}
