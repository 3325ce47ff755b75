"""Throughput of the phantom simulator on ONE core: frames/s of PhantomScene.render and ms per stage.

    OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python bench/bench_sim.py

A render computes image, mask and ground-truth flow. Each frame is at a new force (a palpation ramp), so its
deformation is built afresh; the reference frame's deformation is cached, as in a sequence. The machines
are shared: the run is repeated and the median and best repeat are printed, with each stage's share.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

from usflow.sim import PhantomConfig, PhantomScene  # noqa: E402


def run(image_size: int, n_frames: int, repeats: int, seed: int) -> float:
    """Print frames/s and the per-stage breakdown at one image size; returns the median frames/s."""
    scene = PhantomScene(seed, PhantomConfig(image_size=image_size))
    scene.render(10.0)  # warm-up: numba compilation or cache load
    forces = np.linspace(2.0, 22.0, n_frames)
    rates, stage_runs = [], []
    for r in range(repeats):
        timings: dict[str, float] = {}
        start = time.perf_counter()
        for i, force in enumerate(forces):
            scene.render(float(force + 1e-3 * r), time_s=i / 10.0, timings=timings)
        rates.append(n_frames / (time.perf_counter() - start))
        stage_runs.append(timings)
    best = int(np.argmax(rates))
    print(f"image {image_size}x{image_size}, {n_frames} frames x {repeats} repeats, 1 thread")
    print(f"  scatterers in view: {scene.scatterers_in_view(10.0)[0].size} of {scene.scatterers.x_mm.size} (10 N)")
    print(f"  frames/s: median {np.median(rates):.1f}, best {rates[best]:.1f}, worst {min(rates):.1f}")
    total = sum(stage_runs[best].values())
    print(f"  per frame in the best repeat: {1e3 * total / n_frames:.2f} ms")
    for name, seconds in stage_runs[best].items():
        print(f"    {name:<30s} {1e3 * seconds / n_frames:6.2f} ms  {100 * seconds / total:5.1f} %")
    return float(np.median(rates))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 128])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rates = {size: run(size, args.frames, args.repeats, args.seed) for size in args.sizes}
    base = args.sizes[0]
    for size, rate in rates.items():
        print(f"median frames/s at {size} px: {rate:.1f} ({rate / rates[base]:.2f}x the {base} px rate)")
    if 256 in rates:
        print(f"target >= 50 frames/s at 256 px: {'met' if rates[256] >= 50 else 'NOT met'}")


if __name__ == "__main__":
    main()
