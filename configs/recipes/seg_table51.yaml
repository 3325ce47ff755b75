# Thesis Table 5.1, resumable: one U-Net per training set and seed, each job in <sweep dir>/<job>/training.
#   python train.py -m experiment=seg_table51 recipe=seg_table51 \
#     data.train_set=d2,d10,d2_d10,d2_d10_kconst,d2_d10_kvar,d2_d10_elastic seed=0,1,2 hydra.sweep.dir=outputs/table51
# (the experiment makes data.train_set a key the command line may set; the recipe makes the jobs resumable)
# Rerunning the same command (same sweep dir) skips the jobs whose last.ckpt reached max_steps and resumes an
# interrupted one from its last.ckpt. seconds_per_step: measured on this project's 2-core machine.
stages:
  - name: training
    overrides: [experiment=seg_table51]
    seconds_per_step: 0.75   # 600 steps plus validation and test, two jobs side by side on one thread each (docs/segmentation.md)
    setup_minutes: 0.5       # the test set's 1056 images
