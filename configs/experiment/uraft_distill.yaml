# @package _global_
# U-RAFT alone, trained with two kinds of self-supervision besides the photometric loss (docs/registration.md):
#   python train.py experiment=uraft_distill [loss=cyclic|fa_cyclic]
# * distillation (SMURF-style): the flows of a teacher registrar on the whole training pairs, masked where its
#   forward and backward flows disagree (src/usflow/data/teacher.py). The teacher is DIS at the settings the
#   unsupervised criterion chose on validation (configs/eval.yaml, dis_by_criterion): chosen without ground truth;
# * known-motion pairs (src/usflow/data/known_motion.py): zero motion, shifts and small warps of a training crop.
# The weights were fixed before the run, not tuned: 0.2 each, the known-motion pilot's weight.
defaults:
  - uraft_phantom
  - override /loss: us
  - _self_
task_name: uraft_distill
tags: [uraft, phantom, distillation, known_motion]
model:
  name: uraft_${loss.kind}_distill
data:
  known_motion: {}
  teacher:
    _target_: usflow.baselines.DISRegistrar
    preset: medium
    finest_scale: 0
    variational_alpha: 10.0
    variational_iterations: 20
loss:
  known_motion_weight: 0.2
  teacher_weight: 0.2
