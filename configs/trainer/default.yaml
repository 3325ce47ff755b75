_target_: lightning.pytorch.trainer.Trainer
default_root_dir: ${paths.output_dir}
min_epochs: 1
max_epochs: 10
max_steps: -1       # -1: by epochs; a number of optimiser steps ends the run first
check_val_every_n_epoch: 1
log_every_n_steps: 10
gradient_clip_val: null   # U-RAFT: 1.0 (RAFT recipe)
deterministic: false
use_distributed_sampler: false   # the datamodules shard their own seeded, resumable order (usflow.data.sampling)
plugins:           # checkpoints written atomically (a run killed while saving keeps its previous one)
  - _target_: usflow.tasks.checkpointing.AtomicCheckpointIO
