# Respiratory motion: a static probe over lung (or a subcostal liver/diaphragm view), breathing at a rate drawn
# per sequence in 8-30 breaths/min (src/usflow/sim/respiratory/); no probe force. 60 s at 5 frames/s resolves
# 1 breath/min and keeps a 256 px sequence at ~150 MB (each frame's ground-truth flow is 0.5 MB); the simulator
# takes up to 1000 frames at 1 frame/s or more.
kind: respiratory
sequence_kwargs:
  n_frames: 300
  frame_rate_hz: 5.0
