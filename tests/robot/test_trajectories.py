import numpy as np
import pytest

from usflow.robot.anatomy import VesselMap
from usflow.robot.trajectories import Trajectory
from usflow.robot.trajectories.bayesopt import BayesOptTrajectory, candidate_grid, expected_improvement
from usflow.robot.trajectories.manual import ManualTrajectory, load_waypoints, record_freedrive, save_waypoints
from usflow.robot.trajectories.pointcloud import (PointCloudTrajectory, estimate_normals, remove_outliers,
                                                  simulate_rgbd_scan)

from .conftest import cylinder, flat, saddle


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1)))


@pytest.mark.parametrize("suffix", [".csv", ".yaml"])
def test_waypoint_files_round_trip(tmp_path, suffix):
    traj = record_freedrive(saddle(), n_waypoints=5, seed=3)
    save_waypoints(tmp_path / f"w{suffix}", traj)
    back = load_waypoints(tmp_path / f"w{suffix}")
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-6)
    assert (back.rotations.inv() * traj.rotations).magnitude().max() < 1e-5


def test_manual_source_checks_the_file_and_the_surface(tmp_path):
    surface = saddle()
    save_waypoints(tmp_path / "w.csv", record_freedrive(surface, n_waypoints=4, tilt_noise_deg=4.0))
    plan = ManualTrajectory(name="manual", path=str(tmp_path / "w.csv"))(surface, seed=0)
    assert len(plan.trajectory) == 4
    # the recording lies on the landmark line, each pose tilted by the hand's few degrees
    _, n = surface.penetration(plan.trajectory.positions)
    tilt = _angle_deg(plan.trajectory.rotations.as_matrix()[:, :, 1], n)
    assert np.all(tilt < 15) and np.any(tilt > 0.5)
    higher = flat()
    higher.origin = higher.origin + np.array([0.0, 0.0, 0.05])  # a body 5 cm higher than the recording
    with pytest.raises(ValueError, match="not on surface 'flat'"):
        ManualTrajectory(name="manual", path=str(tmp_path / "w.csv"))(higher, seed=0)
    (tmp_path / "bad.csv").write_text("x,y,z\n0,0,0\n")
    with pytest.raises(ValueError, match="CSV header must be"):
        load_waypoints(tmp_path / "bad.csv")
    with pytest.raises(ValueError, match="path must end in"):
        load_waypoints(tmp_path / "w.txt")


def test_point_cloud_normals_on_a_cylinder_are_within_a_few_degrees(rng):
    surface = cylinder()
    camera = surface.origin + np.array([0, 0, 0.4])
    cloud, outlier = simulate_rgbd_scan(surface, camera, rng, depth_noise_m=0.0007, outlier_fraction=0.03)
    keep = remove_outliers(cloud)
    assert keep[outlier].mean() < 0.15 and keep[~outlier].all()  # DBSCAN drops the flying pixels
    clean = cloud[keep]
    centroids, normals = estimate_normals(clean, camera, k=40)
    uv = centroids[:, :2] - surface.origin[:2]
    interior = np.all(np.abs(uv) < surface.half_extent - 0.01, axis=1)
    err = _angle_deg(normals[interior], surface.normal(uv[interior]))
    assert np.median(err) < 3.0 and np.percentile(err, 95) < 6.0
    assert np.all(normals[interior, 2] > 0)  # oriented towards the camera (outward)


def test_point_cloud_trajectory_points_the_probe_along_the_inward_normal():
    surface = cylinder()
    plan = PointCloudTrajectory(name="pc", n_waypoints=6)(surface, seed=0)
    traj = plan.trajectory
    uv = traj.positions[:, :2] - surface.origin[:2]
    np.testing.assert_allclose(uv[[0, -1]], np.stack((surface.landmarks["start"], surface.landmarks["goal"])), atol=0.003)
    probe_axis = -traj.rotations.as_matrix()[:, :, 1]
    assert np.all(_angle_deg(probe_axis, -surface.normal(uv)) < 5.0)
    assert np.all(np.abs(surface.penetration(traj.positions)[0]) < 0.001)
    assert plan.metrics["outliers_kept"] < 0.15 * plan.metrics["outliers"]


def test_bayesian_optimisation_finds_the_vessels_with_fewer_palpations_than_a_grid():
    surface = flat()
    surface.vessels = VesselMap(centrelines_uv=[[[-0.04, -0.06], [0.0, 0.0], [0.03, 0.06]], [[0.0, 0.0], [0.05, -0.03]]],
                                strengths=[0.7, 0.45])
    plan = BayesOptTrajectory(name="bo", path_length_m=0.09, n_waypoints=6)(surface, seed=2)
    m = plan.metrics
    assert 0 < m["palpations_to_find"] < m["grid_search_palpations_to_find"]
    assert m["palpations"] <= 40 and len(plan.samples) == m["palpations"]
    # the path follows the main vessel: near its centreline and strong along it
    assert m["path_vessel_strength"] > 0.5
    assert plan.trajectory.arc_length[-1] == pytest.approx(0.09, rel=0.15)


def test_expected_improvement_and_grid():
    ei = expected_improvement(np.array([0.0, 1.0, 1.0]), np.array([0.1, 0.1, 1e-9]), best=0.5, xi=0.0)
    assert ei[1] == pytest.approx(0.5, rel=1e-3) and ei[0] < 1e-6 and ei[1] > ei[0]
    grid = candidate_grid(flat(), 0.01, 0.01)
    assert np.all(np.abs(grid) <= flat().half_extent - 0.01 + 1e-12)
    with pytest.raises(ValueError, match="has no vessels"):
        BayesOptTrajectory(name="bo")(flat(), seed=0)


def test_trajectory_validation_and_geometry():
    traj = Trajectory(np.array([[0, 0, 0], [0.03, 0.04, 0], [0.03, 0.04, 0.1]]), np.tile([0, 0, 0, 1.0], (3, 1)))
    np.testing.assert_allclose(traj.arc_length, [0, 0.05, 0.15])
    np.testing.assert_allclose(traj.path_coordinate(np.array([[0.03, 0.04, 0.05], [0.0, 0.0, -1.0]])), [0.1, 0.0])
    with pytest.raises(ValueError, match="must not repeat"):
        Trajectory(np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))
