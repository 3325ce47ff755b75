# Image / vessel-mask samples (vein 1, artery 2) for the U-Net.
defaults:
  - _phantom_default
  - /dataset@default_dataset: palpation
  - _self_
_target_: usflow.data.datamodules.SegmentationDataModule
image_size: null   # resample every split to this height in px (images by area, masks nearest); null: as stored
