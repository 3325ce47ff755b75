"""The U-Net vessel segmenter's training throughput, inference speed and peak memory (docs/benchmarks.md).

    .venv/bin/python bench/bench_unet.py [--size 128] [--batch 8] [--steps 20] [--threads 1]

Random images and three-class masks go through full training steps of the default ``model=unet`` network
(:class:`usflow.models.unet.VesselSegmenter`, Dice + cross-entropy, backward, Adam) after two warm-up steps, then
through ``predict`` in eval mode. Prints the median and fastest seconds per training step, images per second in
training and in inference, and the process's peak resident memory (``ru_maxrss``) before and after. The machines
are shared: run it alone and say what else ran.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from resources import peak_rss_mib
from usflow.losses.segmentation import SegmentationLoss
from usflow.models.unet import VesselSegmenter


def timed(step, repeats: int) -> np.ndarray:
    """Seconds of each of ``repeats`` calls of ``step()`` after two warm-up calls."""
    times = []
    for k in range(repeats + 2):
        start = time.perf_counter()
        step()
        if k >= 2:
            times.append(time.perf_counter() - start)
    return np.array(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    net, loss = VesselSegmenter(), SegmentationLoss()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    images = torch.rand(args.batch, 1, args.size, args.size)
    masks = torch.randint(0, 3, (args.batch, args.size, args.size))
    before = peak_rss_mib()

    def train_step() -> None:
        total = loss(net(images), net.targets(masks))["loss"]
        optimizer.zero_grad()
        total.backward()
        optimizer.step()

    train = timed(train_step, args.steps)
    net.eval()
    infer = timed(lambda: net.predict(images), args.steps)
    params = sum(p.numel() for p in net.parameters())
    print(f"U-Net ({params:,} parameters), {args.size}×{args.size}, batch {args.batch}, {args.threads} thread(s), "
          f"{args.steps} steps")
    print(f"training s/step: median {np.median(train):.3f}, fastest {train.min():.3f}; "
          f"{args.batch / np.median(train):.1f} images/s")
    print(f"inference: {args.batch / np.median(infer):.1f} images/s ({1000 * np.median(infer) / args.batch:.1f} ms/image)")
    print(f"peak resident memory: {before:.0f} MiB before the first step, {peak_rss_mib():.0f} MiB after")


if __name__ == "__main__":
    main()
