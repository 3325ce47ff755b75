"""Phy-UGen's training throughput and peak memory at a stated size and thread count (docs/benchmarks.md).

    .venv/bin/python bench/bench_phyugen.py [--size 128] [--batch 4] [--frames 10] [--steps 10] [--threads 1]
    .venv/bin/python bench/bench_phyugen.py --moments CHECKPOINT   # a trained model's PhyCell moments

Random force sequences of ``--frames`` frames (the phantom default's 2–10 N windows have 10) go through full
training steps of :class:`usflow.tasks.synthesis.SynthesisTask` (rollout with teacher forcing, Eqs 5.2–5.5 and the
moment loss, backward, Adam), after two warm-up steps. Prints the median and fastest seconds per step, windows per
second, and the process's peak resident memory (``ru_maxrss``) before and after. The machines are shared: run it
alone and say what else ran. ``--moments``: instead, how far a trained Phy-UGen's derivative filters are from their
target moments (PhyDNet's constraint), as the largest absolute error per total derivative order ``i + j``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from resources import peak_rss_mib
from usflow.losses.synthesis import SynthesisLoss
from usflow.models.phydnet import moment_loss, moment_matrix, moment_targets
from usflow.models.phyugen import PhyUGen
from usflow.synthesis.variable_stiffness import load_variable_stiffness


def moment_errors(checkpoint: str) -> None:
    """Print, per PhyCell of a trained Phy-UGen, the largest |moment − target| of its filters by total order."""
    model = load_variable_stiffness(checkpoint).model
    for branch, cell in zip(("image", "flow"), model.physics_cells()):
        weight = cell.derivatives.weight.detach()  # (k², C, k, k)
        k = weight.shape[-1]
        error = (moment_matrix(weight.transpose(0, 1)) - moment_targets(k)).abs()  # (C, k², k, k)
        order = torch.arange(k)[:, None] + torch.arange(k)[None, :]
        worst = [float(error[..., order == n].max()) for n in range(2 * k - 1)]
        print(f"{branch} branch PhyCell, moment loss {float(moment_loss(cell).detach()):.4f}; largest |error| by order i+j: "
              + ", ".join(f"{n}: {w:.3f}" for n, w in enumerate(worst)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moments", metavar="CHECKPOINT", help="report a trained model's moment errors instead")
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    if args.moments:
        moment_errors(args.moments)
        return
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    net, loss = PhyUGen(), SynthesisLoss()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    images = torch.rand(args.batch, args.frames, 1, args.size, args.size)
    flows = 3 * torch.randn(args.batch, args.frames, 2, args.size, args.size)
    forces = torch.linspace(2.0, 10.0, args.frames).expand(args.batch, -1)
    before = peak_rss_mib()
    times = []
    for step in range(args.steps + 2):
        start = time.perf_counter()
        observed = torch.rand(args.frames) < 0.5
        observed[0] = True
        out = net.rollout(images=images, flows=flows, forces=forces, observed=observed)
        total = loss(images[:, 1:], flows[:, 1:], out.images, out.warped, out.flows)["loss"]
        total = total + torch.stack([moment_loss(c) for c in net.physics_cells()]).mean()
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
        if step >= 2:
            times.append(time.perf_counter() - start)
    times = np.array(times)
    params = sum(p.numel() for p in net.parameters())
    print(f"Phy-UGen ({params:,} parameters), {args.size}×{args.size}, batch {args.batch} × {args.frames} frames, "
          f"{args.threads} thread(s), {args.steps} steps")
    print(f"s/step: median {np.median(times):.2f}, fastest {times.min():.2f}; "
          f"{args.batch / np.median(times):.2f} windows/s")
    print(f"peak resident memory: {before:.0f} MiB before the first step, {peak_rss_mib():.0f} MiB after")


if __name__ == "__main__":
    main()
