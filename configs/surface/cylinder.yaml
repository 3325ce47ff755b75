# Leg-like cylinder (thigh), radius 80 mm, axis along base x; the landmark path winds 40 deg each
# side of the top while moving 40 mm along the leg.
_target_: usflow.robot.surfaces.Cylinder
name: cylinder
radius_m: 0.08
origin_m: [-0.35, -0.10, 0.10]
half_extent_m: [0.10, 0.055]
landmarks_uv:
  start: [-0.02, -0.045]
  goal: [0.02, 0.045]
vessels:
  _target_: usflow.robot.anatomy.VesselMap
  centrelines_uv: [[[-0.07, -0.03], [0.0, 0.005], [0.07, 0.035]], [[0.0, 0.005], [0.05, -0.035]]]
  strengths: [0.7, 0.45]
  width_m: 0.006
  noise: 0.05
