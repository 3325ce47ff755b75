# Palpation at one location: force sinusoid from force_min_n to force_max_n (n_cycles=0.5: a 2→22 N ramp)
kind: palpation
sequence_kwargs:
  n_frames: 21
  force_min_n: 2.0
  force_max_n: 22.0
  n_cycles: 0.5
  frame_rate_hz: 10.0
