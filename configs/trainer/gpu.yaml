defaults:
  - default
accelerator: gpu
devices: 1
precision: bf16-mixed   # RAFT keeps its correlation volume and coordinates in float32 (models/raft.py)
