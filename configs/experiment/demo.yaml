# @package _global_
# make demo: the Farneback baseline through the whole path on the phantom default.
defaults:
  - override /model: farneback
task_name: demo
tags: [demo]
