# Synthetic-warp pairs for pre-training (src/usflow/data/synthetic.py): the train split's frames, images
# only, warped by random smooth deformations whose flow is known by construction. Validation and test
# use the real force pairs, as in data=palpation_pairs.
defaults:
  - palpation_pairs
  - _self_
_target_: usflow.data.datamodules.SyntheticWarpDataModule
train_length: 20000   # pairs per epoch (a pair is drawn afresh from its index)
warp_seed: 0
warps:                # px of the full frame; see WarpDistribution
  scale_x: 0.15
  scale_y: 0.35
  rotation_deg: 4.0
  translation_px: 25.0
  field_px: 8.0
  grid: 4
  n_bumps: 2
  bump_px: 10.0
  decorrelation: 0.5   # multiplicative speckle re-draw (real pairs: correlation 0.6 at 10 N)
  noise: 0.03
