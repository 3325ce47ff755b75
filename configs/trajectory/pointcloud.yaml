# Method 3: simulated RGB-D scan, DBSCAN outlier removal, PCA normals, landmark start/goal.
_target_: usflow.robot.trajectories.pointcloud.PointCloudTrajectory
name: pointcloud
camera_offset_m: [0.0, 0.0, 0.4]
spacing_m: 0.002
depth_noise_m: 0.0007
outlier_fraction: 0.03
eps_m: 0.006
min_samples: 10
k: 40
n_waypoints: 8
