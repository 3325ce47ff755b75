"""U-RAFT inference on a GPU: single-pair latency and batched throughput at float32 and bfloat16 autocast, with
and without ``torch.compile`` and channels-last, and the EPE each reaches on fresh-location phantom pairs.

    python bench/gpu_inference.py [--weights weights/uraft.pt] [--size 256] [--batches 1 8 32 64] [--iters 12]
        [--locations 8] [--repeats 20] [--compile] [--device cuda] [--out DIR]

Every setting registers the same ``--locations`` pairs (2 N → 10 N); latency is the median of ``--repeats``
batch-1 calls after warm-up (CUDA synchronised), throughput pairs/s at each batch size, EPE the mean over the
pairs of the pixels whose ground truth lies inside the reference. Under bfloat16 autocast RAFT keeps its
correlation volume and coordinates in float32 (``usflow.models.raft``; the settings are those of
``usflow.inference.InferenceRegistrar``, what ``usflow.register(..., device=, precision=)`` runs); the table gives the EPE change against
float32. Shapes are static (one size, fixed iterations), so ``--compile`` can capture CUDA graphs
(``mode="reduce-overhead"``).

On the device machine (``/work/.library/device``), with the repository's ``src`` on ``PYTHONPATH``::

    PYTHONPATH=src python bench/gpu_inference.py --out $OUT/inference --compile

``--device cpu`` runs the same on the CPU (the tests' smoke run, tiny sizes).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from bench_pareto import locations
from usflow.eval.metrics import end_point_error
from usflow.flow import flow_to_torch
from usflow.inference import InferenceRegistrar
from usflow.registration import load_registrar


def pairs(size: int, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """``deformed``, ``reference`` ``(n, 1, size, size)`` in [0, 1], ground truth ``(n, 2, size, size)`` and the
    pixels it is defined on ``(n, size, size)``: the first ``n`` fresh test locations of bench_pareto.py."""
    data = locations(size, n)
    as_images = lambda images: torch.from_numpy(np.stack(images).astype(np.float32) / 255.0)[:, None]  # noqa: E731
    return (as_images([d.deformed for d in data]), as_images([d.reference for d in data]),
            torch.stack([flow_to_torch(d.flow) for d in data]), torch.from_numpy(np.stack([d.inside for d in data])))


def settings(compile_too: bool) -> dict[str, dict]:
    """The precision / memory-layout / compilation settings compared: name → :class:`InferenceRegistrar` options."""
    out = {"float32": {"precision": "float32"},
           "bf16 autocast": {"precision": "bfloat16"},
           "bf16, channels-last": {"precision": "bfloat16", "channels_last": True}}
    if compile_too:
        out["bf16, channels-last, compiled"] = {"precision": "bfloat16", "channels_last": True, "compile": True}
    return out


def timed(run, deformed, reference, device: torch.device, repeats: int) -> float:
    """Median seconds of ``repeats`` calls after three warm-ups."""
    for _ in range(3):
        run(deformed, reference)
    times = []
    for _ in range(repeats):
        _sync(device)
        begin = time.perf_counter()
        run(deformed, reference)
        _sync(device)
        times.append(time.perf_counter() - begin)
    return float(np.median(times))


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default="weights/uraft.pt")
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 8, 32, 64])
    parser.add_argument("--iters", type=int, default=12)
    parser.add_argument("--locations", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--compile", action="store_true", help="also time torch.compile (CUDA graphs)")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--out", default=None, help="a folder for inference.md (printed in any case)")
    args = parser.parse_args()
    if not Path(args.weights).is_file():
        parser.error(f"--weights {args.weights}: no such file (expected a usflow weights file)")
    device = torch.device(args.device)
    deformed, reference, truth, inside = pairs(args.size, args.locations)
    lines = [f"U-RAFT ({Path(args.weights).name}, {args.iters} iterations), {args.size}² pairs, {device} "
             f"({torch.cuda.get_device_name(device) if device.type == 'cuda' else 'CPU'}), torch {torch.__version__}",
             "", "| setting | ms/pair (batch 1) | " + " | ".join(f"pairs/s (batch {b})" for b in args.batches)
             + " | EPE px | EPE change | peak GPU MiB |", "|---|---|" + "---|" * len(args.batches) + "---|---|---|"]
    reference_epe = None
    for name, options in settings(args.compile).items():
        run = InferenceRegistrar(load_registrar(args.weights, num_iters=args.iters), device=device, **options)
        if device.type == "cuda":
            torch.cuda.reset_peak_memory_stats(device)
        d, r = deformed.to(device), reference.to(device)
        flows = torch.cat([run(d[i : i + 1], r[i : i + 1]).cpu() for i in range(len(d))])
        epe = float(end_point_error(flows, truth, inside).mean())
        reference_epe = epe if reference_epe is None else reference_epe
        latency = timed(run, d[:1], r[:1], device, args.repeats)
        rates = [b / timed(run, d[:1].expand(b, -1, -1, -1).contiguous(), r[:1].expand(b, -1, -1, -1).contiguous(),
                            device, max(3, args.repeats // 4)) for b in args.batches]
        peak = torch.cuda.max_memory_allocated(device) / 2**20 if device.type == "cuda" else float("nan")
        lines.append(f"| {name} | {1e3 * latency:.2f} | " + " | ".join(f"{x:.1f}" for x in rates)
                     + f" | {epe:.3f} | {100 * (epe / reference_epe - 1):+.2f} % | {peak:.0f} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        from usflow.result_files import write_text_atomic

        print(f"written to {write_text_atomic(Path(args.out) / 'inference.md', text)}")


if __name__ == "__main__":
    main()
