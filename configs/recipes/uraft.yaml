# U-RAFT's training recipe: what `python train.py model=uraft loss=us|cyclic|fa_cyclic` runs when no experiment is
# chosen (train.yaml `recipe: auto`; `recipe=null` trains the one job instead). Each stage is a train.py job in
# <paths.output_dir>/<name>, started from the previous stage's checkpoint; the user's overrides reach the stages
# marked takes_user_overrides, the others only the seed and the data; rerunning the command with the same
# paths.output_dir skips finished stages and resumes an interrupted one (src/usflow/cli/recipe.py).
# The stages and their settings are those of weights/uraft_pretrain3000.pt (loss=fa_cyclic seed=2), chosen on
# validation by the unsupervised criterion (docs/registration.md, "The shipped network"); weights/uraft_long.pt is
# uraft_long.yaml's (these stages and 2400 more pre-training steps), weights/uraft.pt uraft_warm.yaml's (and 300
# more fine-tuning steps with warm starts). seconds_per_step: measured on this
# project's 2-core machine; they give the estimate printed before the run.
stages:
  # 1. supervised pre-training on known-motion pairs of generated textures (no frame of any dataset)
  - name: pretraining
    overrides: [experiment=uraft_pretrain, trainer.max_steps=1800, trainer.val_check_interval=600, test=false]
    seconds_per_step: 1.73   # 1800 steps in 52 min, 2 threads
  # 2. more of it, four textures in ten with a large anechoic (fluid) region
  - name: pretraining_fluid
    overrides: [experiment=uraft_pretrain, data.fluid_probability=0.4, trainer.max_steps=1200,
                trainer.val_check_interval=300, test=false]
    seconds_per_step: 1.73   # the same network, batch and crop as stage 1
  # 3. fine-tuning on the dataset without ground truth: the chosen loss, distillation of DIS's flows and
  #    known-motion pairs (experiment=uraft_distill), half the pairs reversed, lr 1e-4; the user's overrides apply here
  - name: finetuning
    overrides: [experiment=uraft_distill, data.train_swap=0.5, trainer.max_steps=400, trainer.val_check_interval=100,
                model.optimizer.lr=1.0e-4, model.scheduler.max_lr=1.0e-4]
    seconds_per_step: 5.0    # loss=us: 400 steps and the teacher's flows in 36-40 min, 1 thread, beside another run
    seconds_per_step_by_loss:  # the cyclic losses register each pair twice
      fa_cyclic: 6.5         # 400 steps and the teacher's flows in 45-46 min, 2 threads (seeds 2 and 3, longer start)
      cyclic: 6.4            # fa_cyclic's × their ratio timed side by side (2.08 / 2.11 s per step; docs/benchmarks.md)
    setup_minutes: 2.0       # the teacher's flows of the training pairs
    takes_user_overrides: true   # as every stage that trains on the dataset (the last one if none says so)
    checkpoint: best.ckpt    # of best validation SSIM: what the recipe makes, or the next stage's start
