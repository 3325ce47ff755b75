# Vessel segmentation on paired scans (thesis Table 5.1): train on the set data.train_set names
# (src/usflow/data/segmentation_sets.py), validate on the val locations' real 2 N and 10 N images (what every set
# shares), test on paired scans at every even force 2–22 N at the fresh locations. Images resampled to 128 px.
defaults:
  - _phantom_default
  - /dataset@default_dataset: scanning_paired
  - /dataset@fresh_test_dataset: scanning_paired_all_forces
  - _self_
_target_: usflow.data.datamodules.SegmentationDataModule
image_size: 128
train_set: d2_d10     # d2 | d10 | d2_d10 | d2_d10_kconst | d2_d10_kvar | d2_d10_elastic | d2_d10_kvar_flow
val_forces: [2.0, 10.0]
synthetic:            # written from the default's train split (docs/segmentation.md has the commands)
  kconst: ${paths.data_dir}/phantom_v2_scanning_paired_synthetic_kconst
  kvar: ${paths.data_dir}/phantom_v2_scanning_paired_synthetic_kvar
  kvar_flow: ${paths.data_dir}/phantom_v2_scanning_paired_synthetic_kvar_flow
elastic:              # Rand2DElasticd: U-Net's (Ronneberger et al. 2015) 10 px std on a coarse grid, at 128 px
  spacing: [64, 64]
  magnitude_range: [2.5, 2.5]
  prob: 0.5
batch_size: 8
