"""How the phantom tests registration: speckle size and persistence, and how much one location differs from
the average compression. Results and commands in docs/simulator.md ("Calibration").

    .venv/bin/python bench/phantom_calibration.py                        # this simulator
    .venv/bin/python bench/phantom_calibration.py --simulator-src DIR   # another version's src/ (rendering only)

Speckle: autocorrelation widths (``usflow.eval.speckle``) of the 2 N frame against the clinical crops of
``shared/data/real_frames.npz``. Persistence: the true flow's warp of the 2 N frame against the frame at 10 / 22 N
(ZNCC over pixels whose source is in view, SSIM over the image as in the registration table), and the raw
ZNCC of a 0.3 N step. Variety (this simulator only): the mean-field prior (mean training ground truth at the
nearest force, ``usflow.baselines.MeanFieldPrior``) against each fresh test location's true flow at 2 → 10 N.
Locations: seeds 900000 + i, outside every dataset's seeds (the variety part reads the datasets themselves).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from usflow.eval.metrics import ssim, vessel_iou, zncc
from usflow.eval.speckle import speckle_widths
from usflow.flow import source_inside, warp

ROOT = Path(__file__).resolve().parents[1]
REAL_FRAMES = ROOT.parent / "shared" / "data" / "real_frames.npz"
FORCES = (2.0, 2.3, 10.0, 22.0)
RENDER = """
import sys, numpy as np
from usflow.sim import PhantomScene
seeds, out = [int(s) for s in sys.argv[1].split(",")], sys.argv[2]
arrays = {}
for s in seeds:
    scene = PhantomScene(s)
    for f in %r:
        frame = scene.render(f)
        arrays[f"{s}_{f}_image"], arrays[f"{s}_{f}_flow"], arrays[f"{s}_{f}_mask"] = frame.image, frame.flow, frame.mask
np.savez(out, **arrays)
""" % (FORCES,)


def render(seeds: list[int], simulator_src: str | None) -> dict:
    """Frames at FORCES of each location, rendered by this simulator or the one under ``simulator_src``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "frames.npz"
        env = dict(os.environ, PYTHONPATH=simulator_src or str(ROOT / "src"))
        subprocess.run([sys.executable, "-c", RENDER, ",".join(map(str, seeds)), str(out)], env=env, check=True)
        with np.load(out) as data:
            return dict(data)


def _t(a: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))


def persistence(frames: dict, seeds: list[int]) -> dict[str, list[float]]:
    """Per location: speckle widths, GT-warp ZNCC / SSIM at 10 and 22 N, identity SSIM, 0.3 N ZNCC, vein IoU."""
    out: dict[str, list[float]] = {}

    def add(key, value):
        out.setdefault(key, []).append(float(value))

    for s in seeds:
        ref = frames[f"{s}_2.0_image"]
        axial, lateral = speckle_widths(ref[40:200, 40:216])
        add("speckle axial px", axial)
        add("speckle lateral px", lateral)
        add("ZNCC 2 → 2.3 N (no warp)", zncc(ref, frames[f"{s}_2.3_image"]))
        for force in (10.0, 22.0):
            image, flow = frames[f"{s}_{force}_image"], frames[f"{s}_{force}_flow"]
            warped = warp(ref.astype(np.float32) / 255, flow)
            inside = source_inside(flow)
            add(f"GT-warp ZNCC {force:g} N", zncc(warped, image / 255.0, inside))
            add(f"GT-warp SSIM {force:g} N", ssim(_t(warped)[None, None], _t(image / 255.0)[None, None]))
            add(f"identity SSIM {force:g} N", ssim(_t(ref / 255.0)[None, None], _t(image / 255.0)[None, None]))
            masks = [torch.from_numpy((frames[f"{s}_{f}_mask"] == 1).astype(np.int64))[None] for f in (2.0, force)]
            add(f"vein IoU under GT {force:g} N", vessel_iou(masks[0], masks[1], _t(flow).permute(2, 0, 1)[None]))
    return out


def variety() -> dict[str, list[float]]:
    """Per fresh test location at 2 → 10 N: mean |u_true − u_mean field| / mean |u_true| and both magnitudes."""
    from usflow.baselines.mean_field import MeanFieldPrior
    from usflow.data.datamodules import RegistrationDataModule
    from usflow.data.datasets import ForcePairDataset, PairSpec, ground_truth_between
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("eval", overrides=[f"paths.root_dir={ROOT}", "paths.output_dir=/tmp/unused"])
    from hydra.utils import instantiate

    data = instantiate(cfg.data)
    assert isinstance(data, RegistrationDataModule)
    train = ForcePairDataset(data.split_sequences("train"), data.train_spec)
    prior = MeanFieldPrior.fit(train)
    test = ForcePairDataset(data.split_sequences("test"), PairSpec(2.0, 10.0, 1.0))
    out: dict[str, list[float]] = {}
    for seq, r, d in test.pairs:
        sequence = test.sequences[seq]
        truth = ground_truth_between(sequence, r, d)
        mean = prior(torch.zeros(1, 1, *truth.shape[:2]), torch.zeros(1, 1, *truth.shape[:2]),
                     force_reference=torch.tensor([sequence.force_n[r]]), force_deformed=torch.tensor([sequence.force_n[d]]))
        mean = mean[0].permute(1, 2, 0).numpy()
        inside = source_inside(truth)
        magnitude = np.linalg.norm(truth, axis=-1)[inside].mean()
        difference = np.linalg.norm(truth - mean, axis=-1)[inside].mean()
        for key, value in (("mean |u| px", magnitude), ("mean |u − mean field| px", difference),
                           ("|u − mean field| / |u|", difference / magnitude)):
            out.setdefault(key, []).append(float(value))
    return out


def print_table(title: str, values: dict[str, list[float]]) -> None:
    print(f"\n{title}\n\n| quantity | mean | median | min | max |\n|---|---|---|---|---|")
    for key, v in values.items():
        a = np.asarray(v)
        print(f"| {key} | {a.mean():.3f} | {np.median(a):.3f} | {a.min():.3f} | {a.max():.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--locations", type=int, default=12)
    parser.add_argument("--simulator-src", default=None, help="src/ folder of another usflow checkout (rendering only)")
    parser.add_argument("--no-variety", action="store_true", help="skip the mean-field comparison (needs the datasets)")
    args = parser.parse_args()
    seeds = [900000 + i for i in range(args.locations)]
    with np.load(REAL_FRAMES) as real:
        widths = {name: speckle_widths(real[name]) for name in real.files}
    print("| real crop | speckle axial px | lateral px |\n|---|---|---|")
    for name, (a, lat) in widths.items():
        print(f"| {name} | {a:.2f} | {lat:.2f} |")
    print_table(f"Speckle and persistence, {args.locations} locations ({args.simulator_src or 'this simulator'})",
                persistence(render(seeds, args.simulator_src), seeds))
    if not args.no_variety and args.simulator_src is None:
        print_table("Variety: fresh test locations, 2 → 10 N", variety())


if __name__ == "__main__":
    main()
