# @package _global_
# U-RAFT fine-tuned on needle videos (thesis Table 4.3, "fine-tuned on needle data"): the shipped network
# (weights/uraft.pt) trained on 10 % of the needle training insertions with the recipe's fine-tuning (the chosen
# loss, distillation of DIS's flows, known-motion pairs, pairs both ways) at lr 1e-4:
#   python train.py experiment=uraft_needle [loss=cyclic] [data.train_fraction=0.1]
defaults:
  - uraft_distill
  - override /data: needle_pairs
  - _self_
task_name: uraft_needle
tags: [uraft, needle, finetune]
model:
  name: uraft_${loss.kind}_needle
  net:
    pretrained: ${paths.root_dir}/weights/uraft.pt
  optimizer:
    lr: 1.0e-4
  scheduler:
    max_lr: 1.0e-4
data:
  train_fraction: 0.1
  train_swap: 0.5
trainer:
  max_steps: 400
  val_check_interval: 100
