# Registration pairs by force from palpation sequences (reference at 2 N).
defaults:
  - _phantom_default
  - /dataset@default_dataset: palpation
  - _self_
_target_: usflow.data.datamodules.RegistrationDataModule
feature_radius: null   # px; SIFT feature maps for loss=fa_cyclic (set by that loss config)
train_crop: null       # px; random square training crops (RAFT trains faster on crops)
known_motion: null     # {} or KnownMotion kwargs: a known-motion pair per training item (src/usflow/data/known_motion.py)
known_motion_images: crops  # or textures: the known-motion pair is a generated texture's, moved as in pre-training (src/usflow/data/textures.py)
known_motion_files: null     # scanner images (DICOM / video paths, or pydicom-data:<name>) whose crops make some known-motion pairs (src/usflow/data/image_crops.py)
known_motion_file_probability: 0.5  # the share of known-motion pairs made from them when known_motion_files are given
teacher: null          # a registrar config (_target_: ...): its flows of the whole training pairs become pseudo-labels (src/usflow/data/teacher.py)
train_swap: 0.0        # probability that a training pair is presented reversed (decompression too; drops the GT flow from training items)
train_pairs: {reference_force_n: 2.0, deformed_force_n: [3.0, 22.0], tolerance_n: 1.0}   # a force or [low, high]; a reference range pairs any two frames once (src/usflow/data/datasets.py, PairSpec)
val_pairs: {reference_force_n: 2.0, deformed_force_n: 10.0, tolerance_n: 1.0}
test_pair_sets:
  pairs_2N_10N: {reference_force_n: 2.0, deformed_force_n: 10.0, tolerance_n: 1.0}
  pairs_2N_22N: {reference_force_n: 2.0, deformed_force_n: 22.0, tolerance_n: 1.0}
