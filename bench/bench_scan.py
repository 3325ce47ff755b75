"""Wall time of one scan: 10 s of simulated time at 500 Hz on the kinematic mock, with imaging.

    .venv/bin/python bench/bench_scan.py [--repeats 3] [--surface saddle] [--trajectory manual]

For each controller, on the same trajectory, noise and anatomy: the control loop (5000 periods of
read → control → safety → command) and the imaging (frames at 10 Hz of simulated time, two
phantom renders each) are timed separately, ``--repeats`` times; the table gives medians and the
real-time factor (simulated / wall seconds). Planning and the phantom's construction are timed
once. Absolute times on shared machines are noisy; the ratios between controllers hold.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import open_dict
from scipy.spatial.transform import Rotation

from usflow.robot.experiment import simulate_scan

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("slerp", "ff", "slerp_ff_fixed", "slerp_ff_var")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--surface", default="saddle")
    parser.add_argument("--trajectory", default="manual")
    args = parser.parse_args()
    configs = {name: _config(name, args.surface, args.trajectory) for name in CONTROLLERS}
    cfg = configs[CONTROLLERS[0]]
    t0 = time.perf_counter()
    surface = instantiate(cfg.surface)
    trajectory = instantiate(cfg.trajectory)(surface, int(cfg.seed)).trajectory
    t_plan = time.perf_counter() - t0
    contact = instantiate(cfg.contact)
    t0 = time.perf_counter()
    imager = instantiate(cfg.imaging, _partial_=True)(surface=surface, contact=contact, seed=int(cfg.seed))
    t_scene = time.perf_counter() - t0
    speed = float(trajectory.arc_length[-1] / (cfg.duration_s - cfg.hold_s))
    print(f"{cfg.duration_s:.0f} s at {cfg.robot.rate_hz:.0f} Hz, frames at {cfg.imaging.rate_hz:.0f} Hz, "
          f"{args.surface} / {args.trajectory}; planning {t_plan:.2f} s, phantom scene {t_scene:.2f} s (once)")
    print(f"{'controller':18s} {'loop s':>8s} {'imaging s':>10s} {'scan s':>8s} {'x real time':>12s} {'vs SLERP':>9s}")
    base = None
    for name, cfg in configs.items():
        loops, images = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            log = simulate_scan(cfg, instantiate(cfg.controller), surface, contact, trajectory, speed)
            t1 = time.perf_counter()
            imager(log.t_s, log.position, Rotation.from_quat(log.quaternion).as_matrix(), trajectory, cfg.hold_s)
            loops.append(t1 - t0)
            images.append(time.perf_counter() - t1)
        loop, image = float(np.median(loops)), float(np.median(images))
        total = loop + image
        base = base or total
        print(f"{name:18s} {loop:8.2f} {image:10.2f} {total:8.2f} {cfg.duration_s / total:12.1f} {total / base:9.2f}")


def _config(controller: str, surface: str, trajectory: str):
    with initialize_config_dir(config_dir=str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("scan", overrides=[f"controller={controller}", f"surface={surface}", f"trajectory={trajectory}"])
    with open_dict(cfg):
        cfg.root_dir = str(ROOT)
    return cfg


if __name__ == "__main__":
    main()
