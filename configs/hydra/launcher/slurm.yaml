# A sweep on a SLURM cluster, one job per setting (the hydra-submitit-launcher plugin: pip install -e '.[cluster]'):
#   python train.py -m hydra/launcher=slurm experiment=uraft_phantom loss=us,cyclic,fa_cyclic seed=1,2,3
# Each job is an ordinary train.py run: SLURM's SIGTERM at the time limit makes it save checkpoints/last.ckpt at the
# end of its current step (usflow.tasks.checkpointing); resubmit with ckpt_path=last and the same paths.log_dir.
defaults:
  - submitit_slurm
timeout_min: 240
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 8
mem_gb: 32
partition: null
