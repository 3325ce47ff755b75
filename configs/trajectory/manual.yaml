# Method 1: waypoints recorded in freedrive (one file per surface, see usflow.robot.trajectories.manual).
_target_: usflow.robot.trajectories.manual.ManualTrajectory
name: manual
path: ${root_dir}/configs/trajectory/waypoints/${surface.name}.csv
max_distance_m: 0.01
