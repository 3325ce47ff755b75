"""Online tracking rate: frames per second registering a video to its first frame with
:class:`usflow.StreamingRegistrar` (the first frame's features computed once, each frame warm-started from the
previous frame's flow), with fixed and adaptive RAFT iterations, against per-pair registration and DIS.

    .venv/bin/python bench/bench_video.py [--sizes 128 256] [--frames 30] [--threads 2] [--uraft weights/uraft.pt]
        [--iters 4 12] [--stop-below 0.05] [--seed 1000000000]

The video is one fresh test location pressed from 2 N to 12 N over ``--frames`` frames (the phantom's exact flow to
the first frame for every frame). Rate: frames / wall time of the whole loop after one warm-up frame; EPE: the
mean over frames of the mean over the pixels whose ground truth lies inside the first frame.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from usflow.baselines import DISRegistrar
from usflow.eval.metrics import end_point_error
from usflow.flow import flow_to_torch
from usflow.registration import registrar_for
from usflow.sim import PhantomConfig, PhantomScene
from usflow.streaming import StreamingRegistrar


def video(size: int, n_frames: int, seed: int) -> list:
    """``n_frames`` frames of one location from 2 N to 12 N, each with its flow from the first frame."""
    scene = PhantomScene(seed, PhantomConfig(image_size=size))
    return [scene.render(float(f)) for f in np.linspace(2.0, 12.0, n_frames)]


def track(stream_for, frames) -> tuple[float, float]:
    """(frames per second, mean EPE px) of registering every frame to the first; ``stream_for(first)`` gives a
    callable ``frame -> flow (H, W, 2)``."""
    stream = stream_for(frames[0].image)
    stream(frames[1].image)  # warm-up
    stream = stream_for(frames[0].image)
    begin = time.perf_counter()
    flows = [stream(f.image) for f in frames]
    rate = len(frames) / (time.perf_counter() - begin)
    epes = [float(end_point_error(flow_to_torch(u)[None], flow_to_torch(f.flow)[None],
                                  torch.from_numpy(f.inside_reference)[None])) for u, f in zip(flows, frames)]
    return rate, float(np.mean(epes))


def streams(args) -> dict:
    """Row name → ``first frame -> (frame -> flow)``."""
    def uraft(k, stop=None):
        return registrar_for("uraft", args.uraft, k, stop)

    def per_pair(net):
        return lambda first: (lambda frame: StreamingRegistrar(net, first, warm_start=False)(frame))

    top = max(args.iters)
    rows = {f"U-RAFT {top} it, each pair from scratch": per_pair(uraft(top))}
    for k in args.iters:
        rows[f"U-RAFT {k} it, streaming (cached features, warm)"] = (
            lambda first, k=k: StreamingRegistrar(uraft(k), first))
    rows[f"U-RAFT ≤{top} it, streaming, stop < {args.stop_below:g} px"] = (
        lambda first: StreamingRegistrar(uraft(top, args.stop_below), first))
    rows["DIS (defaults), streaming (warm)"] = lambda first: StreamingRegistrar(DISRegistrar(), first)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[128, 256])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--uraft", default="weights/uraft.pt")
    parser.add_argument("--iters", nargs="+", type=int, default=[4, 12], metavar="K")
    parser.add_argument("--stop-below", type=float, default=0.05)
    parser.add_argument("--seed", type=int, default=1_000_000_000, help="the location (default: the first fresh one)")
    args = parser.parse_args()
    if not Path(args.uraft).is_file():
        parser.error(f"--uraft {args.uraft}: no such file (expected a usflow weights file)")
    if args.frames < 2:
        parser.error(f"--frames {args.frames}: expected at least 2")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    print(f"{args.frames} frames, 2 → 12 N, location seed {args.seed}, {args.threads} thread(s)\n")
    print("| size | tracker | frames/s | EPE px |\n|---|---|---|---|")
    for size in args.sizes:
        frames = video(size, args.frames, args.seed)
        for name, stream_for in streams(args).items():
            rate, epe = track(stream_for, frames)
            print(f"| {size} | {name} | {rate:.2f} | {epe:.2f} |", flush=True)


if __name__ == "__main__":
    main()
