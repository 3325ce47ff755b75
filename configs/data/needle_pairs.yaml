# Registration pairs of needle-insertion videos (no probe force): every frame t as the deformed image, frame t + 5
# its reference, as the needle task registers them (eval.py task=needle). The phantom default simulates 20
# insertions (14 train, 6 val) on first use; the test split is the needle's fresh test set.
defaults:
  - _phantom_default
  - /dataset@default_dataset: needle
  - _self_
_target_: usflow.data.datamodules.RegistrationDataModule
default_dataset:
  n_sequences: 20
fresh_test_locations: 12
feature_radius: null
train_crop: null
known_motion: null
known_motion_images: crops
teacher: null
train_swap: 0.0
train_pairs: {frame_gap: 5}
val_pairs: {frame_gap: 5}
test_pair_sets:
  gap_5_frames: {frame_gap: 5}
