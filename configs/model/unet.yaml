# U-Net vessel segmentation (thesis Section 5.3.2): MONAI's residual U-Net on one B-mode channel, trained by
# Dice + cross-entropy, checkpointed by val/vessel_iou. `python train.py model=unet` runs configs/recipes/unet.yaml
# (experiment=unet: data=segmentation at 128 px, its callbacks and schedule); `recipe=null` with your own settings.
_target_: usflow.tasks.segmentation.SegmentationTask
name: unet
net:
  _target_: usflow.models.unet.VesselSegmenter
  mode: classes              # classes: background / vein / artery (the mask labels); vessel: background / vessel
  channels: [16, 32, 64, 128]   # per level; each level after the first halves the resolution (401,940 parameters)
  num_res_units: 2
  dropout: 0.0
loss:
  _target_: usflow.losses.segmentation.SegmentationLoss
  dice_weight: 1.0
  ce_weight: 1.0
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
scheduler: null
