# Flat gel block (blue-gel phantom): top face z = 0.10 m in the base frame.
_target_: usflow.robot.surfaces.FlatBlock
name: flat
origin_m: [-0.35, -0.10, 0.10]
half_extent_m: [0.08, 0.07]
landmarks_uv:
  start: [-0.01, -0.045]
  goal: [0.01, 0.045]
vessels:
  _target_: usflow.robot.anatomy.VesselMap
  centrelines_uv: [[[-0.04, -0.06], [0.0, 0.0], [0.03, 0.06]], [[0.0, 0.0], [0.05, -0.03]]]
  strengths: [0.7, 0.45]
  width_m: 0.006
  noise: 0.05
