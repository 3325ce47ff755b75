"""Manual reference trajectory (thesis 3.2.2, method 1): waypoints recorded in freedrive.

A waypoint file lists probe poses in the robot base frame, one per row:

* CSV: header ``x_m,y_m,z_m,qx,qy,qz,qw`` (metres; quaternion scalar-last);
* YAML: ``waypoints: [{position_m: [x, y, z], quaternion_xyzw: [qx, qy, qz, qw]}, ...]``.

On the real arm the rows come from ``getActualTCPPose`` while the user places the probe in
freedrive. For the mock, :func:`record_freedrive` simulates such a session — a few waypoints along
the landmark line, each placed with a human's position and tilt errors — and
``python -m usflow.robot.trajectories.manual configs/surface/saddle.yaml OUT.csv`` writes one.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
import yaml

from usflow.robot.surfaces import Surface
from usflow.robot.trajectories.base import Trajectory, TrajectoryPlan

__all__ = ["load_waypoints", "save_waypoints", "record_freedrive", "ManualTrajectory"]

_COLUMNS = ["x_m", "y_m", "z_m", "qx", "qy", "qz", "qw"]


def load_waypoints(path: str | Path) -> Trajectory:
    """Read a waypoint file (``.csv``, ``.yaml`` or ``.yml``, format in the module docstring)."""
    path = Path(path)
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != _COLUMNS:
                raise ValueError(f"path {path}: CSV header must be {','.join(_COLUMNS)}, got {reader.fieldnames}")
            rows = np.array([[float(r[c]) for c in _COLUMNS] for r in reader])
    elif path.suffix in (".yaml", ".yml"):
        data = yaml.safe_load(path.read_text())
        try:
            rows = np.array([list(w["position_m"]) + list(w["quaternion_xyzw"]) for w in data["waypoints"]], dtype=float)
        except (KeyError, TypeError) as err:
            raise ValueError(f"path {path}: expected 'waypoints' with position_m and quaternion_xyzw ({err})") from None
    else:
        raise ValueError(f"path must end in .csv, .yaml or .yml, got {path.name}")
    if rows.ndim != 2 or rows.shape[1] != 7:
        raise ValueError(f"path {path}: every waypoint needs 3 position and 4 quaternion values")
    return Trajectory(rows[:, :3], rows[:, 3:])


def save_waypoints(path: str | Path, trajectory: Trajectory) -> None:
    """Write ``trajectory`` as a waypoint file; the format follows the suffix (.csv / .yaml)."""
    path = Path(path)
    if path.suffix == ".csv":
        with path.open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(_COLUMNS)
            writer.writerows(np.hstack((trajectory.positions, trajectory.quaternions)).round(7).tolist())
    elif path.suffix in (".yaml", ".yml"):
        rows = [{"position_m": p.round(7).tolist(), "quaternion_xyzw": q.round(7).tolist()}
                for p, q in zip(trajectory.positions, trajectory.quaternions)]
        path.write_text(yaml.safe_dump({"waypoints": rows}, sort_keys=False))
    else:
        raise ValueError(f"path must end in .csv, .yaml or .yml, got {path.name}")


def record_freedrive(surface: Surface, *, n_waypoints: int = 4, position_noise_m: float = 0.001,
                     tilt_noise_deg: float = 4.0, seed: int = 0) -> Trajectory:
    """Simulated freedrive recording: ``n_waypoints`` probe poses on the landmark line of ``surface``,
    each off by Gaussian position noise (m, per axis) and a tilt about the probe's x and z axes
    (degrees, per axis), as a person placing the probe by hand."""
    uv = surface.landmark_line(n_waypoints)
    exact = Trajectory.from_surface_points(surface.point(uv), surface.normal(uv))
    return exact.perturbed(np.random.default_rng(seed), position_std_m=position_noise_m, tilt_std_deg=tilt_noise_deg)


class ManualTrajectory:
    """Trajectory source that replays a waypoint file.

    Args:
        name: label in tables and plots.
        path: the waypoint file. It must have been recorded on the surface being scanned: every
            waypoint must lie within ``max_distance_m`` of it.
        max_distance_m: tolerance of that check, metres.
    """

    def __init__(self, *, name: str, path: str, max_distance_m: float = 0.01):
        self.name = str(name)
        self.path = Path(path)
        self.max_distance = float(max_distance_m)

    def __call__(self, surface: Surface, seed: int) -> TrajectoryPlan:
        """The recorded trajectory (``seed`` is unused: the recording is fixed)."""
        trajectory = load_waypoints(self.path)
        depth, _ = surface.penetration(trajectory.positions)
        if not np.all(np.abs(depth) <= self.max_distance):
            raise ValueError(f"path {self.path}: waypoints are not on surface {surface.name!r} "
                             f"(max distance {self.max_distance * 1e3:.0f} mm)")
        return TrajectoryPlan(trajectory, trajectory.positions, {"waypoints": len(trajectory)})


def main(argv: list[str] | None = None) -> None:
    """CLI: simulate a freedrive recording on a surface config and write it as a waypoint file."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("surface_config", help="a configs/surface/*.yaml file")
    parser.add_argument("out", help="output waypoint file (.csv or .yaml)")
    parser.add_argument("--waypoints", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    surface = instantiate(OmegaConf.load(args.surface_config))
    save_waypoints(args.out, record_freedrive(surface, n_waypoints=args.waypoints, seed=args.seed))


if __name__ == "__main__":
    main()
