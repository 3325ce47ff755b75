# U-RAFT's recipe with 1.8 times the pre-training (5400 steps): uraft.yaml's stages and, before the fine-tuning,
# its fluid stage continued by 2400 steps with a fresh one-cycle schedule (warm-up to lr 4e-4, then annealed).
# The longer pre-training lowers the network's precision floor on known shifts (docs/registration.md, "A precision
# floor"). The recipe of weights/uraft_long.pt, chosen on validation by the unsupervised criterion over two seeds
# (docs/registration.md, "The shipped network: longer pre-training"): `python train.py model=uraft loss=fa_cyclic
# seed=2 recipe=uraft_long` (`make uraft URAFT_RECIPE=uraft_long`); about 3 h 20 min on 2 CPU threads (resumable),
# or bench/gpu_uraft.py --recipe uraft_long. weights/uraft.pt adds a stage after its fine-tuning (uraft_warm.yaml).
base: uraft
insert_after: pretraining_fluid
stages:
  # 3. more of stage 2, from its end
  - name: pretraining_more
    overrides: [experiment=uraft_pretrain, data.fluid_probability=0.4, trainer.max_steps=2400,
                trainer.val_check_interval=600, test=false]
    seconds_per_step: 1.73   # 2400 steps in 70 min, 2 threads (seed 3; seed 2: 80 min, partly beside another run)
