# Inguinal-fold-like saddle: a crease along base y whose flanks rise with slope 0.5 (27 deg), rounded
# over 6 mm at the bottom, crossed by a convex ridge (radius 80 mm) along it; the landmark path crosses
# the fold diagonally, where the normal swings by ~50 deg within a centimetre.
_target_: usflow.robot.surfaces.Saddle
name: saddle
fold_slope: 0.5
crease_radius_m: 0.006
ridge_radius_m: 0.08
origin_m: [-0.35, -0.10, 0.10]
half_extent_m: [0.07, 0.07]
landmarks_uv:
  start: [-0.03, -0.04]
  goal: [0.03, 0.04]
vessels:
  _target_: usflow.robot.anatomy.VesselMap
  centrelines_uv: [[[-0.05, -0.06], [0.0, 0.0], [0.04, 0.06]], [[0.0, 0.0], [-0.05, 0.04]]]
  strengths: [0.7, 0.45]
  width_m: 0.006
  noise: 0.05
