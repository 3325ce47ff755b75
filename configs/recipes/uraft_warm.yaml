# uraft_long.yaml's stages and, after its fine-tuning, 600 more fine-tuning steps with the same loss and settings,
# the known-motion pairs weighted 1.0 (x5) and half of them warm-started from their flow plus a smooth error of up
# to 4 px (loss.warm_start_probability=0.5): what video tracking asks, which starts each frame from the previous
# frame's flow; its training pairs join any two frames of a location (1-20 N apart), not only the 2 N frame to the
# others; its known-motion pairs made from crops magnified 1-2x (+data.known_motion.zoom_max=2.0); every pair run
# through the network on frames resampled 1.5x (+model.net.input_scale=1.5); drawn with the command's seed + 1 (of
# the two seeds run for this stage, the rule shipped seed 3); exported with 12 update iterations (test_num_iters;
# trained with 6). The recipe of weights/uraft.pt (docs/registration.md, "Warm-start training from the shipped
# network (a pilot)", "Pairs between any two frames in the warm-start stage", "Magnified known-motion pairs (a
# pilot)" and "The network on resampled frames"): `python train.py model=uraft loss=fa_cyclic seed=2
# recipe=uraft_warm` (`make uraft`); the user's overrides (the loss) reach both fine-tuning stages. About 4 h 45 on
# 2 CPU threads (resumable), or bench/gpu_uraft.py --recipe uraft_warm. Its product is the last stage's last.ckpt.
base: uraft_long
insert_after: finetuning
stages:
  # 5. the fine-tuning continued from its end, with warm-started known-motion pairs
  - name: warm_start
    overrides: [experiment=uraft_distill, data.train_swap=0.5, trainer.max_steps=600, trainer.val_check_interval=200,
                model.optimizer.lr=1.0e-4, model.scheduler.max_lr=1.0e-4, loss.known_motion_weight=1.0,
                loss.warm_start_probability=0.5, 'data.train_pairs.reference_force_n=[2.0,22.0]',
                'data.train_pairs.deformed_force_n=[2.0,22.0]', +data.known_motion.zoom_max=2.0,
                +model.net.input_scale=1.5]
    seed_offset: 1
    test_num_iters: 12
    seconds_per_step: 5.0    # fa_cyclic's 6.5 measured at 1.5x (one thread beside another training); us and cyclic
    seconds_per_step_by_loss: {fa_cyclic: 6.5, cyclic: 6.4}   # as measured at scale 1
    setup_minutes: 18.0      # the teacher's flows of the 4410 pairs between any two frames (18 min, 2 threads)
    takes_user_overrides: true
