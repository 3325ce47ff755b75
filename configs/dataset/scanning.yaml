# Scanning: the probe translates laterally at a constant force
kind: scanning
sequence_kwargs:
  n_frames: 40
  force_n: 8.0
  speed_mm_s: 5.0
  frame_rate_hz: 10.0
