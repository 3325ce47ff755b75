# Robotic scan experiment (thesis Section 3.3) on the kinematic mock:
#   python scan.py controller=slerp|ff|slerp_ff_fixed|slerp_ff_var surface=flat|cylinder|saddle \
#                  trajectory=manual|bayesopt|pointcloud
#   python scan.py -m controller=slerp,ff,slerp_ff_fixed,slerp_ff_var surface=flat,cylinder,saddle
# Each run also simulates the two bounds (arm locked at constant force; force control off).
defaults:
  - controller: slerp_ff_fixed
  - surface: saddle
  - trajectory: manual
  - paths: default   # outputs/scan/runs/<time>/ in the repository, wherever scan.py is run from
  - hydra: default
  - _self_

task_name: scan
seed: 0
root_dir: ${paths.root_dir}
output_dir: ${paths.output_dir}

duration_s: 10.0            # simulated time of one scan
hold_s: 1.0                 # the reference waits at P_0 while contact is made; statistics start after it
approach_clearance_m: 0.002 # the probe starts this far above P_0 along its axis
desired_force_n: [0.0, -8.0, 0.0]   # f_d in the probe frame (N), thesis Section 3.2.3

mount:
  _target_: usflow.robot.frames.ProbeMount
  translation_m: [0.0, 0.0, 0.12]
  euler_xyz_deg: [-90.0, 0.0, 0.0]

robot:
  _target_: usflow.robot.mock.KinematicMock
  rate_hz: 500
  sensor:
    _target_: usflow.robot.ft_sensor.FTSensor
    bias: [0.6, -0.9, 0.4, 0.01, -0.02, 0.01]
    white_std: [0.15, 0.15, 0.15, 0.002, 0.002, 0.002]
    contact_std_per_n: [0.03, 0.02, 0.03, 0.001, 0.0005, 0.001]
    contact_correlation_s: 0.03
    seed: ${seed}

contact:
  _target_: usflow.robot.contact.ContactModel
  stiffness_n_per_m: 2000.0
  damping_ns_per_m: 30.0
  friction_coefficient: 0.05
  face_width_m: 0.04
  face_elevation_m: 0.01

safety:
  _target_: usflow.robot.safety.SafetyMonitor
  limits:
    _target_: usflow.robot.safety.SafetyLimits
    max_force_n: 25.0
    stale_after_s: 0.05
    min_manipulability: 0.01
    max_linear_m_s: 0.05
    max_angular_rad_s: 0.75

imaging:
  _target_: usflow.robot.imaging.ScanImager
  desired_force_n: ${desired_force_n}
  rate_hz: 10.0
  scene:
    _target_: usflow.sim.PhantomScene
    _convert_: object        # hand PhantomConfig over as the dataclass, not a DictConfig
    _args_:
      - ${seed}
      - _target_: usflow.sim.PhantomConfig
        image_size: 128
  coupling:
    _target_: usflow.robot.imaging.CouplingModel
    full_contact_depth_m: 0.001
    face_width_m: ${contact.face_width_m}
    face_elevation_m: ${contact.face_elevation_m}
    dropout_level: 0.04

bounds:                     # null skips them
  locked:                   # sensor zeroed out of contact, arm moved to the path's middle at 8 N, held still
    _target_: usflow.robot.controller.HoldController
    name: locked (upper bound)
  force_off:
    _target_: usflow.robot.controller.ScanController
    name: force off (lower bound)
    orientation: slerp
    force: null
    position_gain_per_s: ${controller.position_gain_per_s}
    orientation_gain_per_s: ${controller.orientation_gain_per_s}
    press_depth_m: 0.004    # 8 N / 2000 N/m: the nominal depth, applied blindly

hydra:
  callbacks:
    scan_summary:
      _target_: usflow.robot.summary.ScanSummary
