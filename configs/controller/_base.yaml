# Shared by every scanning controller: the force law (Eqs 3.5-3.7) and the trackers.
_target_: usflow.robot.controller.ScanController
force:
  _target_: usflow.robot.force_feedback.ForceFeedback
  gains: [0.6, 0.004, 0.6]         # D_x rad/s/N, D_y m/s/N, D_z rad/s/N
  desired_force_n: ${desired_force_n}
gain: null
position_gain_per_s: 5.0
orientation_gain_per_s: 4.0
