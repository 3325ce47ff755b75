# Paired scanning (thesis Section 5.3.2): one lateral sweep per location, repeated at each force at identical probe
# positions; each position is one force sequence <location>_p<k> (frames at the forces in order, masks, flows).
# python generate.py dataset=scanning_paired out_dir=DIR (train and val at 2 N and 10 N);
# python generate.py dataset=scanning_paired_all_forces fresh_test=true out_dir=DIR (the test set, 2–22 N)
kind: scanning_paired
sequence_kwargs:
  n_positions: 12       # probe positions per sweep, step_mm apart, centred on the location's palpation position
  step_mm: 1.0
  forces: [2.0, 10.0]
  frame_rate_hz: 10.0
