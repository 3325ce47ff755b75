# @package _global_
# python train.py -m hparams_search=farneback_grid : grid over Farneback's window and polynomial neighbourhood,
# each run scored by the validation SSIM (optimized_metric); the best setting is printed and every job listed in
# <sweep dir>/sweep_summary.md. (Not the pyramid depth: OpenCV stops its pyramid at about 32 px, so at 256 px
# levels above 3 all run as 3.)
defaults:
  - override /model: farneback
train: true
test: false
hydra:
  sweeper:
    params:
      model.net.winsize: 11,21,31
      model.net.poly_n: 5,7
