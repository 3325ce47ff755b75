# U-Net vessel segmentation: what `python train.py model=unet` runs (train.yaml `recipe: auto`; `recipe=null` trains
# the one job with your own data and trainer settings). One stage, in <paths.output_dir>/training; rerunning the
# command resumes it from its last.ckpt. seconds_per_step: measured on this project's 2-core machine.
stages:
  - name: training
    overrides: [experiment=unet]
    seconds_per_step: 0.5    # 0.43 s per step on one thread (128 px, batch 8) plus each epoch's validation
