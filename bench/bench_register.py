"""Time per 256×256 pair of registrars, at a stated thread count, with DIS timed in the same run as the yardstick.

    .venv/bin/python bench/bench_register.py CHECKPOINT_OR_WEIGHTS ... [--threads 2] [--repeats 20] [--size 256]
        [--iters K ...]

Each registrar (the given checkpoints or weights files, e.g. U-RAFT alone, and the tuned DIS, ``dis_by_epe`` of
configs/eval.yaml) registers the same pair ``--repeats`` times after one warm-up; the median and the fastest
time are printed with the ratio to DIS's median. The machines are shared: run it alone, and compare ratios.
``--iters``: each network (a RAFT registrar) also at these update-iteration counts (the trained count otherwise).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from usflow.baselines import DISRegistrar
from usflow.models.raft import iteration_variants
from usflow.registration import load_registrar
from usflow.sim import PhantomConfig, PhantomScene

TUNED_DIS = {"finest_scale": 0, "variational_alpha": 80.0, "variational_iterations": 20}  # configs/eval.yaml, dis_by_epe


def pair(size: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A phantom pair ``(deformed, reference)``, each ``(1, 1, size, size)`` in [0, 1]: 10 N against 2 N."""
    scene = PhantomScene(0, PhantomConfig(image_size=size))
    to_tensor = lambda frame: torch.from_numpy(frame.image.astype(np.float32) / 255.0)[None, None]  # noqa: E731
    return to_tensor(scene.render(10.0)), to_tensor(scene.render(2.0))


@torch.no_grad()
def time_ms(registrar, deformed: torch.Tensor, reference: torch.Tensor, repeats: int) -> np.ndarray:
    """Wall-clock ms of ``repeats`` registrations of one pair, after one warm-up."""
    registrar(deformed, reference)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        registrar(deformed, reference)
        times.append(1e3 * (time.perf_counter() - start))
    return np.array(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*", help="usflow checkpoints or weights files")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--iters", nargs="*", type=int, default=[], metavar="K", help="networks also at K iterations")
    args = parser.parse_args()
    missing = [c for c in args.checkpoints if not Path(c).is_file()]
    if missing:
        parser.error(f"{missing[0]}: no such file (expected a usflow checkpoint or weights file)")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    deformed, reference = pair(args.size)
    registrars = {"dis_by_epe": DISRegistrar(**TUNED_DIS)}
    for path in args.checkpoints:
        name = Path(path).name if Path(path).suffix != ".ckpt" else str(Path(path))
        registrars.update(iteration_variants(name, load_registrar(path).eval(), args.iters))
    medians = {}
    print(f"{args.size}x{args.size} pair, {args.threads} thread(s), {args.repeats} repeats")
    for name, registrar in registrars.items():
        ms = time_ms(registrar, deformed, reference, args.repeats)
        medians[name] = float(np.median(ms))
        print(f"  {name}: median {medians[name]:.1f} ms, fastest {ms.min():.1f} ms, "
              f"{medians[name] / medians['dis_by_epe']:.2f}x DIS")


if __name__ == "__main__":
    main()
