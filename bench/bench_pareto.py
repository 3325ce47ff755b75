"""Registration methods side by side on the same fresh-location phantom pairs (2 N → 10 N): latency through
``usflow.register``, batched throughput, peak memory and end-point error, at several image sizes; the EPE-time
figure; U-RAFT's FLOP rate against this machine's matrix-multiply rate.

    .venv/bin/python bench/bench_pareto.py [--sizes 128 256 512] [--locations 6] [--threads 2] [--out DIR]
        [--uraft weights/uraft.pt] [--pipeline weights/uraft_dis_vr_chain.pt] [--iters 4 6 12] [--stop-below 0.05]
        [--large-iters 4 6 12] [--skip demons ...]

Rows: identity, Farneback, DIS and Demons at their defaults; U-RAFT alone at each ``--iters`` count, from zero and
warm-started from its own flow of the previous frame (8 N: how a video is tracked), and warm-started with adaptive
iterations (``--stop-below`` px, not tuned); the pipeline file; raft_large at each ``--large-iters`` count, **timing
only** (no raft_large is trained by U-RAFT's recipe: untrained weights, its EPE is not reported). Latency: the median over the locations of one
``usflow.register`` call (conversion, padding, every stage; the network built once and reused, as ``register``
does). Throughput: ``usflow.register_batch`` over all the locations at once. Peak memory: the process's resident
memory sampled during the method's calls (it includes what earlier rows left allocated). EPE: mean over the pixels
whose ground truth lies inside the reference frame, mean over locations. The machines are shared: run it alone
and compare ratios to DIS, which are measured in the same run.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch.utils.flop_counter import FlopCounterMode  # noqa: E402

import usflow  # noqa: E402
from usflow.data.generate import fresh_test_seeds  # noqa: E402
from usflow.flow import flow_to_torch  # noqa: E402
from usflow.eval.metrics import end_point_error  # noqa: E402
from usflow.models.raft import RAFTRegistrar  # noqa: E402
from usflow.registration import registrar_for, save_registrar  # noqa: E402
from usflow.result_files import save_figure, write_csv_atomic, write_text_atomic  # noqa: E402
from usflow.sim import PhantomConfig, PhantomScene  # noqa: E402

REFERENCE_N, PREVIOUS_N, DEFORMED_N = 2.0, 8.0, 10.0
CLASSICAL = ("identity", "farneback", "dis", "demons")
COLUMNS = ["size", "method", "iterations", "warm_start", "ms_per_pair", "x_dis", "pairs_per_s", "peak_rss_mib",
           "epe_px", "epe_std_px", "epe_per_location_px"]


@dataclass
class Location:
    """One fresh test location at one size: frames ``(H, W)`` uint8 at 2, 8 and 10 N and the 2 → 10 N ground truth."""

    reference: np.ndarray
    previous: np.ndarray
    deformed: np.ndarray
    flow: np.ndarray  # (H, W, 2)
    inside: np.ndarray  # (H, W) bool


@dataclass(frozen=True)
class Row:
    """A method and setting: ``register`` keyword arguments, and whether it starts from the previous frame's flow."""

    name: str
    method: str
    kwargs: dict = field(default_factory=dict)
    iterations: str = ""
    warm_start: bool = False
    timing_only: bool = False  # an untrained network: its EPE means nothing


def locations(size: int, n: int) -> list[Location]:
    out = []
    for seed in fresh_test_seeds(n):
        scene = PhantomScene(seed, PhantomConfig(image_size=size))
        target = scene.render(DEFORMED_N)
        out.append(Location(scene.render(REFERENCE_N).image, scene.render(PREVIOUS_N).image, target.image,
                            target.flow, target.inside_reference))
    return out


def rows(args, large_weights: str | None = None) -> list[Row]:
    """The rows to measure; ``large_weights``: an untrained raft_large weights file for the timing-only rows."""
    out = [Row(m, m) for m in CLASSICAL if m not in args.skip]
    uraft = {"checkpoint": args.uraft}
    for k in args.iters:
        out.append(Row(f"uraft ({k} it)", "uraft", {**uraft, "num_iters": k}, str(k)))
        out.append(Row(f"uraft ({k} it, warm)", "uraft", {**uraft, "num_iters": k}, str(k), warm_start=True))
    top = max(args.iters)
    out.append(Row(f"uraft (≤{top} it, warm, stop < {args.stop_below:g} px)", "uraft",
                   {**uraft, "num_iters": top, "stop_below_px": args.stop_below}, f"≤{top}", warm_start=True))
    if args.pipeline and "pipeline" not in args.skip:
        out.append(Row(f"pipeline {Path(args.pipeline).stem}", "pipeline", {"checkpoint": args.pipeline}, "as trained"))
    for k in args.large_iters if large_weights else []:
        out.append(Row(f"raft_large, untrained ({k} it, timing only)", "uraft", {"checkpoint": large_weights, "num_iters": k},
                       str(k), timing_only=True))
    return out


class PeakMemory:
    """The process's peak resident memory (MiB), sampled every few ms while the block runs."""

    def __enter__(self):
        self.peak, self._running = _rss_mib(), True
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._running = False
        self._thread.join()

    def _sample(self):
        while self._running:
            self.peak = max(self.peak, _rss_mib())
            time.sleep(0.005)


def _rss_mib() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096 / 2**20


def measure(row: Row, data: list[Location]) -> dict:
    """Latency, throughput, memory and EPE of one row on ``data``."""
    times, epes = [], []
    with PeakMemory() as memory:
        starts = [usflow.register(d.reference, d.previous, row.method, **row.kwargs) if row.warm_start else None
                  for d in data]  # the previous frame's flow, by the method itself (not timed)
        usflow.register(data[0].reference, data[0].deformed, row.method, **row.kwargs, flow_init=starts[0])  # warm-up
        for d, start in zip(data, starts):
            begin = time.perf_counter()
            flow = usflow.register(d.reference, d.deformed, row.method, **row.kwargs, flow_init=start)
            times.append(1e3 * (time.perf_counter() - begin))
            epes.append(float(end_point_error(flow_to_torch(flow)[None], flow_to_torch(d.flow)[None],
                                              torch.from_numpy(d.inside)[None])))
        refs, defs = np.stack([d.reference for d in data]), np.stack([d.deformed for d in data])
        init = np.stack(starts) if row.warm_start else None
        begin = time.perf_counter()
        usflow.register_batch(refs, defs, row.method, **row.kwargs, flow_init=init)
        batch_s = time.perf_counter() - begin
    return {"method": row.name, "iterations": row.iterations, "warm_start": row.warm_start,
            "ms_per_pair": float(np.median(times)), "pairs_per_s": len(data) / batch_s,
            "peak_rss_mib": memory.peak,
            **({"epe_px": float("nan"), "epe_std_px": float("nan"), "epe_per_location_px": ""} if row.timing_only else
               {"epe_px": float(np.mean(epes)), "epe_std_px": float(np.std(epes)),
                "epe_per_location_px": " ".join(f"{e:.2f}" for e in epes)})}


def matmul_gflops(threads: int, n: int = 1024, repeats: int = 10) -> float:
    """This machine's float32 matrix-multiply rate at ``threads`` threads (GFLOP/s, best of ``repeats``)."""
    a, b = torch.rand(n, n), torch.rand(n, n)
    a @ b
    best = min(_timed(lambda: a @ b) for _ in range(repeats))
    return 2 * n**3 / best / 1e9


def _timed(fn) -> float:
    begin = time.perf_counter()
    fn()
    return time.perf_counter() - begin


# the parts of RAFT whose FLOPs are reported (torchvision's module names under RAFTRegistrar.raft)
RAFT_PARTS = {"feature encoder": "feature_encoder", "context encoder": "context_encoder",
              "update block": "update_block", "of which the ConvGRU": "update_block.recurrent_block"}


def uraft_flops(checkpoint: str, size: int, iterations: int) -> tuple[float, dict[str, float]]:
    """FLOPs of one U-RAFT registration of a ``size``² pair (torch's FLOP counter: convolutions and matmuls), and
    those of each of :data:`RAFT_PARTS`."""
    net = registrar_for("uraft", checkpoint, iterations)
    image = torch.rand(1, 1, size, size)
    with torch.no_grad(), FlopCounterMode(display=False, depth=4) as counter:
        net(image, image)
    per_module = {name: sum(counts.values()) for name, counts in counter.get_flop_counts().items()}
    parts = {part: float(per_module.get(f"RAFTRegistrar.raft.{module}", 0)) for part, module in RAFT_PARTS.items()}
    return float(counter.get_total_flops()), parts


def pareto_figure(results: list[dict], path: Path) -> Path:
    """EPE against ms per pair (log scale), one colour per size, the Pareto front of each size drawn (timing-only
    rows left out)."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for size, colour in zip(sorted({r["size"] for r in results}), ("tab:blue", "tab:orange", "tab:green", "tab:red")):
        mine = sorted((r for r in results if r["size"] == size and np.isfinite(r["epe_px"])), key=lambda r: r["ms_per_pair"])
        ax.scatter([r["ms_per_pair"] for r in mine], [r["epe_px"] for r in mine], color=colour, label=f"{size} px")
        for r in mine:
            ax.annotate(r["method"], (r["ms_per_pair"], r["epe_px"]), fontsize=6, xytext=(3, 2), textcoords="offset points")
        front, best = [], float("inf")
        for r in mine:
            if r["epe_px"] < best:
                front.append(r)
                best = r["epe_px"]
        ax.step([r["ms_per_pair"] for r in front], [r["epe_px"] for r in front], where="post", color=colour, alpha=0.5)
    ax.set_xscale("log")
    ax.set_xlabel("ms per pair (usflow.register, batch 1)")
    ax.set_ylabel("EPE px (2 N → 10 N, fresh locations)")
    ax.set_title("Registration: error against time (lines: the Pareto front of each size)")
    ax.legend()
    fig.tight_layout()
    return save_figure(fig, path)


def table(results: list[dict]) -> str:
    header = ["size", "method", "ms/pair", "× DIS", "pairs/s (batch)", "peak RSS MiB", "EPE px"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in results:
        lines.append(f"| {r['size']} | {r['method']} | {r['ms_per_pair']:.1f} | {r['x_dis']:.2f} | "
                     f"{r['pairs_per_s']:.2f} | {r['peak_rss_mib']:.0f} | {_epe(r)} |")
    return "\n".join(lines) + "\n"


def measure_sizes(sizes: list[int], n_locations: int, measured: list[Row]) -> list[dict]:
    """Every row at every size (:func:`measure`), each result with its size and its time as a multiple of DIS's."""
    results = []
    for size in sizes:
        data = locations(size, n_locations)
        mine = []
        for row in measured:
            mine.append({"size": size, **measure(row, data)})
            print(f"{size} px  {row.name}: {mine[-1]['ms_per_pair']:.1f} ms, EPE {_epe(mine[-1])} px", flush=True)
        dis = next(r["ms_per_pair"] for r in mine if r["method"] == "dis")
        results += [{**r, "x_dis": r["ms_per_pair"] / dis} for r in mine]
    return results


def _epe(result: dict) -> str:
    if not np.isfinite(result["epe_px"]):
        return "timing only"
    return f"{result['epe_px']:.2f} ± {result['epe_std_px']:.2f}"


def untrained_large(folder: Path) -> str:
    """An untrained raft_large weights file in ``folder`` (seeded, so every run times the same network)."""
    torch.manual_seed(0)
    return str(save_registrar(RAFTRegistrar(variant="raft_large"), folder / "raft_large_untrained.pt"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[128, 256, 512])
    parser.add_argument("--locations", type=int, default=6)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--uraft", default="weights/uraft.pt", help="U-RAFT weights or checkpoint (the network alone)")
    parser.add_argument("--pipeline", default="weights/uraft_dis_vr_chain.pt", help="a pipeline file ('' for none)")
    parser.add_argument("--iters", nargs="+", type=int, default=[4, 6, 12], metavar="K")
    parser.add_argument("--stop-below", type=float, default=0.05, help="adaptive iterations' tolerance, px")
    parser.add_argument("--large-iters", nargs="*", type=int, default=[4, 6, 12], metavar="K",
                        help="raft_large (untrained) timing rows at these iteration counts (none: no rows)")
    parser.add_argument("--skip", nargs="*", default=[], choices=[*CLASSICAL, "pipeline"])
    parser.add_argument("--out", default="outputs/bench_pareto", help="a new folder for the table, CSV and figure")
    args = parser.parse_args()
    for path in filter(None, (args.uraft, args.pipeline)):
        if not Path(path).is_file():
            parser.error(f"{path}: no such file (expected a usflow weights file or checkpoint)")
    if "dis" in args.skip:
        parser.error("--skip dis: DIS is the yardstick every row is compared with")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    out = Path(args.out)
    with tempfile.TemporaryDirectory() as scratch:
        measured = rows(args, untrained_large(Path(scratch)) if args.large_iters else None)
        results = measure_sizes(args.sizes, args.locations, measured)
    gflops = matmul_gflops(args.threads)
    size, top = 256 if 256 in args.sizes else args.sizes[0], max(args.iters)
    flops, parts = uraft_flops(args.uraft, size, top)
    ms = next(r["ms_per_pair"] for r in results if r["size"] == size and r["method"] == f"uraft ({top} it)")
    efficiency = (f"U-RAFT ({top} iterations, {size} px): {flops / 1e9:.2f} GFLOP per pair in {ms:.1f} ms = "
                  f"{flops / ms / 1e6:.2f} GFLOP/s; float32 matmul here: {gflops:.1f} GFLOP/s "
                  f"({100 * flops / ms / 1e6 / gflops:.1f} % of it); at that rate the FLOPs alone take "
                  f"{flops / gflops / 1e6:.1f} ms. GFLOP by part: "
                  + ", ".join(f"{part} {value / 1e9:.2f}" for part, value in parts.items()))
    text = (f"{args.locations} fresh locations, 2 N → 10 N, {args.threads} thread(s)\n\n{table(results)}\n{efficiency}\n")
    write_text_atomic(out / "pareto.md", text)
    write_csv_atomic(out / "pareto.csv", COLUMNS, [[r[c] for c in COLUMNS] for r in results])
    pareto_figure(results, out / "registration_pareto.png")
    print(text)
    print(f"written to {out}")


if __name__ == "__main__":
    main()
