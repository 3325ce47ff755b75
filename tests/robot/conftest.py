"""Shared builders for the robot tests: surfaces, trajectories and a mock at a scan start."""

from __future__ import annotations

import numpy as np
import pytest

from usflow.robot.experiment import approach_pose, start_joints
from usflow.robot.kinematics import Kinematics
from usflow.robot.mock import KinematicMock
from usflow.robot.frames import ProbeMount
from usflow.robot.surfaces import Cylinder, FlatBlock, Saddle
from usflow.robot.trajectories import Trajectory

ORIGIN = (-0.35, -0.10, 0.10)
LANDMARKS = {"start": [-0.02, -0.045], "goal": [0.02, 0.045]}


def flat() -> FlatBlock:
    return FlatBlock(name="flat", origin_m=ORIGIN, half_extent_m=(0.08, 0.07), landmarks_uv=LANDMARKS)


def cylinder() -> Cylinder:
    return Cylinder(name="cylinder", radius_m=0.08, origin_m=ORIGIN, half_extent_m=(0.1, 0.06), landmarks_uv=LANDMARKS)


def saddle() -> Saddle:
    return Saddle(name="saddle", fold_slope=0.5, crease_radius_m=0.006, ridge_radius_m=0.08, origin_m=ORIGIN,
                  half_extent_m=(0.07, 0.07), landmarks_uv=LANDMARKS)


def exact_trajectory(surface, n: int = 5) -> Trajectory:
    uv = surface.landmark_line(n)
    return Trajectory.from_surface_points(surface.point(uv), surface.normal(uv))


def mock_above_start(surface, trajectory, clearance_m: float = 0.002, **kwargs) -> KinematicMock:
    kin, mount = Kinematics(), ProbeMount()
    q0 = start_joints(kin, mount, approach_pose(trajectory, clearance_m))
    return KinematicMock(surface=surface, q0=q0, kinematics=kin, mount=mount, **kwargs)


@pytest.fixture
def rng():
    return np.random.default_rng(0)
