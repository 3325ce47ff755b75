# The paired sweep at every even force 2–22 N, fewer positions: the segmentation test set at the fresh locations
# (python generate.py dataset=scanning_paired_all_forces fresh_test=true out_dir=DIR)
defaults:
  - scanning_paired
  - _self_
sequence_kwargs:
  n_positions: 4
  step_mm: 4.0
  forces: [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0]
