"""Time per pair of U-RAFT in torch and in onnxruntime (its ONNX export), on the CPU at a stated thread count.

    .venv/bin/python bench/bench_onnx.py [CHECKPOINT] [--size 256] [--threads 1] [--repeats 20] [--iters K]

The network of CHECKPOINT (default: weights/uraft.pt) is exported by :func:`usflow.export.export_onnx` for
``size × size`` pairs (into a temporary folder), then the torch network and an onnxruntime CPU session of the
export each register the phantom pair of bench_register.py (10 N against 2 N): two untimed warm-up runs, then
``--repeats`` timed ones. Prints a Markdown table of the median and fastest ms per pair and the ratio to torch,
with the largest |ONNX − torch| flow difference on that pair. The machines are shared: run it alone.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from bench_register import pair
from bench_unet import timed
from usflow.export import export_onnx
from usflow.registration import load_registrar

DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[1] / "weights" / "uraft.pt"


def onnx_session(path: Path, threads: int) -> ort.InferenceSession:
    """An onnxruntime CPU session of the model at ``path`` on ``threads`` threads."""
    options = ort.SessionOptions()
    options.intra_op_num_threads, options.inter_op_num_threads = threads, 1
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def runners(net: torch.nn.Module, session: ort.InferenceSession) -> dict:
    """``{runtime: run(deformed, reference) → flow (1, 2, H, W) numpy}``: the torch ``net`` and the onnxruntime
    ``session`` of its export; the images are ``(1, 1, H, W)`` tensors."""

    @torch.no_grad()
    def run_torch(deformed: torch.Tensor, reference: torch.Tensor) -> np.ndarray:
        return net(deformed, reference).numpy()

    def run_onnx(deformed: torch.Tensor, reference: torch.Tensor) -> np.ndarray:
        return session.run(["flow"], {"deformed": deformed.numpy(), "reference": reference.numpy()})[0]

    return {"torch": run_torch, "onnxruntime": run_onnx}


def table(ms: dict[str, np.ndarray]) -> list[str]:
    """Markdown rows: each runtime's median and fastest ms per pair, and its median over torch's."""
    rows = ["| runtime | ms/pair (median) | fastest ms | × torch |", "|---|---|---|---|"]
    for name, times in ms.items():
        rows.append(f"| {name} | {np.median(times):.1f} | {times.min():.1f} | "
                    f"{np.median(times) / np.median(ms['torch']):.2f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", nargs="?", default=str(DEFAULT_CHECKPOINT), help="a RAFT checkpoint or weights file")
    parser.add_argument("--size", type=int, default=256, help="pair size, px (a multiple of 8, at least 64)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--iters", type=int, default=None, metavar="K", help="update iterations (default: as trained)")
    args = parser.parse_args()
    if not Path(args.checkpoint).is_file():
        parser.error(f"{args.checkpoint}: no such file (expected a usflow checkpoint or weights file of a RAFT)")
    torch.set_num_threads(args.threads)
    deformed, reference = pair(args.size)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        onnx_path = export_onnx(args.checkpoint, Path(folder) / "uraft.onnx", height=args.size, width=args.size,
                                num_iters=args.iters)
        export_s = time.perf_counter() - start
        net = load_registrar(args.checkpoint, num_iters=args.iters)
        run = runners(net, onnx_session(onnx_path, args.threads))
        ms = {name: 1e3 * timed(lambda f=f: f(deformed, reference), args.repeats) for name, f in run.items()}
        difference = np.abs(run["onnxruntime"](deformed, reference) - run["torch"](deformed, reference)).max()
    print(f"{Path(args.checkpoint).name}, {net.num_iters} iterations, {args.size}x{args.size} pair, {args.threads} thread(s), "
          f"{args.repeats} repeats; export {export_s:.1f} s; max |ONNX - torch| {difference:.1e} px")
    print("\n".join(table(ms)))


if __name__ == "__main__":
    main()
