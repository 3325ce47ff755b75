"""Reference trajectories (thesis 3.2.2): manual waypoints, Bayesian-optimised palpation, point cloud."""

from usflow.robot.trajectories.base import Trajectory, TrajectoryPlan

__all__ = ["Trajectory", "TrajectoryPlan"]
