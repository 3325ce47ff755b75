"""The scan experiment of thesis Section 3.3: one controller and the two bounds on one body.

:func:`run_experiment` (called by ``scan.py`` with the composed Hydra config):

1. builds the surface, plans the reference trajectory with the chosen source, builds the controller;
2. simulates the scan on the kinematic mock: the probe starts ``approach_clearance_m`` above P_0,
   holds there for ``hold_s`` (the reference waits at P_0 while contact is made), then the
   reference sweeps to P_T at constant speed for the rest of ``duration_s``;
3. simulates the thesis' two bounds with the same noise and anatomy: **locked** (upper) — the F/T
   sensor is zeroed out of contact, the arm is moved to the middle of the path, normal to the
   surface, pressed to exactly the desired force, and held still; and **force off** (lower) on the
   same trajectory — SLERP orientation with the force law replaced by position control
   ``press_depth_m`` below the reference;
4. renders the frames (:class:`~usflow.robot.imaging.ScanImager`) and scores them by ZNCC;
5. writes ``metrics.json``, ``results.md``, ``traces_<run>.npz`` and the figures to ``output_dir``.

Statistics cover the sweep (``t ≥ hold_s``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from usflow.robot import plots
from usflow.robot.contact import ContactModel
from usflow.robot.controller import HoldController, PathReference, ScanController
from usflow.robot.frames import ProbeMount, probe_orientation, transform
from usflow.robot.imaging import ImagingResult, ScanImager
from usflow.robot.kinematics import Kinematics
from usflow.robot.loop import ScanLog, run_scan
from usflow.robot.surfaces import Surface
from usflow.robot.trajectories import Trajectory
from usflow.result_files import write_atomic, write_text_atomic

__all__ = ["HOME_Q", "run_experiment", "simulate_scan", "scan_statistics", "results_table", "locked_pose",
           "start_joints", "approach_pose"]

HOME_Q = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
"""Seed of the inverse kinematics: flange pointing down, elbow up."""


def start_joints(kinematics: Kinematics, mount: ProbeMount, probe_pose: np.ndarray) -> np.ndarray:
    """Joint angles ``(6,)`` that put the probe at ``probe_pose`` ``(4, 4)``, on the branch of :data:`HOME_Q`."""
    return kinematics.inverse(mount.tool_pose(probe_pose), HOME_Q)


def approach_pose(trajectory: Trajectory, clearance_m: float) -> np.ndarray:
    """P_0 lifted ``clearance_m`` back along its probe axis, ``(4, 4)``."""
    rot = trajectory.rotations[0]
    return transform(rot, trajectory.positions[0] + clearance_m * rot.as_matrix()[:, 1])


def locked_pose(surface: Surface, trajectory: Trajectory, contact: ContactModel, force_n: float) -> np.ndarray:
    """Probe pose ``(4, 4)`` at the surface below the path's midpoint, along the true normal, pressed
    in until the face carries ``force_n`` newtons — where the thesis' upper bound holds the probe."""
    s = trajectory.arc_length
    mid = np.array([np.interp(s[-1] / 2, s, trajectory.positions[:, k]) for k in range(3)])
    uv = mid[:2] - surface.origin[:2]
    normal = surface.normal(uv)
    rot = probe_orientation(normal, trajectory.positions[-1] - trajectory.positions[0])

    def pose(depth: float) -> np.ndarray:
        return transform(rot, surface.point(uv) - depth * normal)

    depth = brentq(lambda d: contact.wrench(surface, pose(d)).normal_force_n - force_n, -0.01, 0.03)
    return pose(depth)


def scan_statistics(log: ScanLog, imaging: ImagingResult, surface: Surface, start_s: float) -> dict:
    """Sweep statistics of one run: ZNCC mean/std, F/T force mean/std per axis (N), tilt from the
    true normal (degrees), frames, stop reason."""
    sweep = log.t_s >= start_s
    force = log.wrench[sweep, :3]
    y_axis = Rotation.from_quat(log.quaternion[sweep]).as_matrix()[:, :, 1]
    _, normal = surface.penetration(log.position[sweep])
    tilt = np.degrees(np.arccos(np.clip(np.sum(y_axis * normal, axis=1), -1.0, 1.0)))
    return {
        "zncc_mean": float(imaging.zncc.mean()),
        "zncc_std": float(imaging.zncc.std()),
        "force_mean_n": force.mean(axis=0).round(4).tolist() if force.size else [np.nan] * 3,
        "force_std_n": force.std(axis=0).round(4).tolist() if force.size else [np.nan] * 3,
        "tilt_mean_deg": float(tilt.mean()) if tilt.size else float("nan"),
        "coupling_mean": float(imaging.coupling.mean()),
        "frames": int(imaging.zncc.size),
        "stop_reason": log.stop_reason,
    }


def results_table(runs: dict[str, dict], names: dict[str, str]) -> str:
    """Markdown table of :func:`scan_statistics` rows ``runs`` (key → stats) labelled by ``names``."""
    head = "| run | ZNCC | f_x N | f_y N | f_z N | tilt ° | stop |\n|---|---|---|---|---|---|---|\n"
    rows = []
    for key, st in runs.items():
        forces = " | ".join(f"{m:+.2f} ± {s:.2f}" for m, s in zip(st["force_mean_n"], st["force_std_n"]))
        rows.append(f"| {names[key]} | {st['zncc_mean']:.3f} ± {st['zncc_std']:.3f} | {forces} | "
                    f"{st['tilt_mean_deg']:.1f} | {st['stop_reason'] or '-'} |")
    return head + "\n".join(rows) + "\n"


def simulate_scan(cfg: DictConfig, controller: ScanController | HoldController, surface: Surface,
                  contact: ContactModel, trajectory: Trajectory, speed_m_s: float,
                  hold_pose: np.ndarray | None = None) -> ScanLog:
    """One scan on a fresh mock (``cfg.robot``, ``cfg.mount``, ``cfg.safety``) from the approach pose
    above P_0, the reference moving at ``speed_m_s`` after ``cfg.hold_s``; with ``hold_pose`` the
    sensor is zeroed there and the arm then moved to ``hold_pose`` ``(4, 4)`` before the loop starts."""
    kinematics, mount = Kinematics(), instantiate(cfg.mount)
    start = start_joints(kinematics, mount, approach_pose(trajectory, cfg.approach_clearance_m))
    # objects are bound through partials: instantiate() would turn dataclass arguments into configs
    robot = instantiate(cfg.robot, _partial_=True)(surface=surface, contact=contact, kinematics=kinematics,
                                                   mount=mount, q0=start)
    if hold_pose is not None:
        robot.zero_wrench()
        robot.move_to(kinematics.inverse(mount.tool_pose(hold_pose), start))
    safety = instantiate(cfg.safety, _partial_=True)(kinematics=kinematics)
    path = PathReference(trajectory, speed_m_s=speed_m_s, hold_s=cfg.hold_s)
    return run_scan(robot, controller, path, duration_s=cfg.duration_s, safety=safety, zero_sensor=hold_pose is None)


def run_experiment(cfg: DictConfig) -> dict:
    """Run the scan experiment described by ``cfg`` (configs/scan.yaml); returns the metrics dict."""
    if cfg.duration_s <= cfg.hold_s:
        raise ValueError(f"duration_s ({cfg.duration_s}) must exceed hold_s ({cfg.hold_s})")
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()
    surface: Surface = instantiate(cfg.surface)
    source = instantiate(cfg.trajectory)
    plan = source(surface, int(cfg.seed))
    trajectory = plan.trajectory
    contact: ContactModel = instantiate(cfg.contact)
    imager: ScanImager = instantiate(cfg.imaging, _partial_=True)(surface=surface, contact=contact, seed=int(cfg.seed))
    speed = float(trajectory.arc_length[-1] / (cfg.duration_s - cfg.hold_s))
    # run key -> (controller, pose the arm is locked at or None)
    setups: dict[str, tuple[ScanController | HoldController, np.ndarray | None]] = {
        "controller": (instantiate(cfg.controller), None)}
    if cfg.bounds:
        hold = locked_pose(surface, trajectory, contact, imager.desired_force_n)
        setups["locked"] = (instantiate(cfg.bounds.locked), hold)
        setups["force_off"] = (instantiate(cfg.bounds.force_off), None)
    runs, logs, frames, names = {}, {}, {}, {}
    for key, (controller, hold_pose) in setups.items():
        log = simulate_scan(cfg, controller, surface, contact, trajectory, speed, hold_pose)
        rotations = Rotation.from_quat(log.quaternion).as_matrix()
        imaging = imager(log.t_s, log.position, rotations, trajectory, start_s=cfg.hold_s)
        runs[key] = scan_statistics(log, imaging, surface, cfg.hold_s)
        logs[key], frames[key], names[key] = log, imaging, controller.name
        traces = {**log.arrays(), "frame_t_s": imaging.t_s, "frame_x_mm": imaging.probe_x_mm,
                  "frame_force_n": imaging.force_n, "frame_zncc": imaging.zncc, "frame_coupling": imaging.coupling}
        write_atomic(out / f"traces_{key}.npz", lambda partial, traces=traces: np.savez_compressed(partial, **traces))
    metrics = {"surface": surface.name, "trajectory": source.name, "controller": names["controller"], "names": names,
               "runs": runs, "planning": plan.metrics, "sweep_start_s": float(cfg.hold_s),
               "desired_force_n": imager.desired_force_n, "simulation_wall_s": time.perf_counter() - wall}
    write_text_atomic(out / "metrics.json", json.dumps(metrics, indent=2))
    title = f"Scan on the {surface.name} surface, {metrics['trajectory']} trajectory"
    write_text_atomic(out / "results.md", f"# {title}\n\n{results_table(runs, names)}")
    sweep = {names[k]: log.wrench[log.t_s >= cfg.hold_s, :3] for k, log in logs.items()}
    plots.force_boxplots(sweep, out / "force_boxplots.png", desired=imager.desired_force_n)
    plots.traces(logs["controller"], surface, out / "traces.png", start_s=cfg.hold_s)
    plots.path_over_surface(surface, trajectory, {names[k]: log.position for k, log in logs.items()}, plan.samples,
                            out / "path.png")
    plots.example_frames(frames["controller"].examples, out / "frames.png")
    plots.zncc_along_path({names[k]: f for k, f in frames.items()}, out / "zncc.png")
    print((out / "results.md").read_text())
    print(f"outputs written to: {out}")
    return metrics
