# Method 2: GP + expected-improvement palpation, then the ridge of the posterior mean.
_target_: usflow.robot.trajectories.bayesopt.BayesOptTrajectory
name: bayesopt
n_initial: 5
max_palpations: 40
min_palpations: 15
ei_tolerance: 0.001
grid_spacing_m: 0.004
margin_m: 0.01
path_margin_m: 0.025
path_length_m: 0.09
n_waypoints: 6
normal_noise_deg: 2.0
found_fraction: 0.9
