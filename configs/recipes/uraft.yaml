# U-RAFT's training recipe: what `python train.py model=uraft loss=us|cyclic|fa_cyclic` runs when no experiment is
# chosen (train.yaml `recipe: auto`; `recipe=null` trains the one job instead). Each stage is a train.py job in
# <paths.output_dir>/<name>, started from the previous stage's checkpoint; rerunning the command with the same
# paths.output_dir skips finished stages and resumes an interrupted one (src/usflow/cli/recipe.py).
# seconds_per_step: measured on this project's 2-core machine (docs/registration.md, "Pre-training on generated
# textures"); they give the estimate printed before the run.
stages:
  # 1. supervised pre-training on known-motion pairs of generated textures (no frame of any dataset)
  - name: pretraining
    overrides: [experiment=uraft_pretrain, trainer.max_steps=1800, trainer.val_check_interval=600, test=false]
    seconds_per_step: 1.73   # 1800 steps in 52 min, 2 threads, alone
  # 2. fine-tuning on the dataset without ground truth: the chosen loss, distillation of DIS's flows and
  #    known-motion pairs (experiment=uraft_distill), at lr 1e-4; the user's overrides apply here
  - name: finetuning
    overrides: [experiment=uraft_distill, trainer.max_steps=400, trainer.val_check_interval=100,
                model.optimizer.lr=1.0e-4, model.scheduler.max_lr=1.0e-4]
    seconds_per_step: 5.0    # 400 steps and the teacher's flows in 36 min, 1 thread, beside another run
    setup_minutes: 2.0       # the teacher's flows of the training pairs
