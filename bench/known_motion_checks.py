"""Does a registrar read motion from the images, or answer with a template? Checks with a known answer.

    .venv/bin/python bench/known_motion_checks.py CHECKPOINT ... [--classical farneback dis] [--out FILE.md]
        [--frames real|validation] [--threads 1]

For each registrar (a usflow checkpoint or weights file: a network or a pipeline; or a classical method by
name) and each frame, :func:`usflow.eval.known_motion.known_motion_checks`: mean |u| between two identical
copies and between two copies with independent noise (σ = 2 grey levels), and the mean error on a known
(+2, −1) px shift and on a smooth warp of up to 4 px. ``--frames real``: the clinical crops of
``shared/data/real_frames.npz`` (reported only, never used to choose anything); ``validation``: the 2 N frame
of each validation location of the phantom default (what a choice may look at). Prints a Markdown table
(mean over frames, and the worst frame) and writes it to ``--out`` when given (never overwritten).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from usflow.eval.known_motion import CHECKS, known_motion_checks
from usflow.registration import CLASSICAL, load_registrar, read_checkpoint

ROOT = Path(__file__).resolve().parents[1]
REAL_FRAMES = ROOT.parent / "shared" / "data" / "real_frames.npz"


def frames(kind: str) -> dict[str, np.ndarray]:
    """Named ``(H, W)`` uint8 frames: the clinical crops, or the phantom default's validation frames at 2 N."""
    if kind == "real":
        with np.load(REAL_FRAMES) as data:
            return {name: data[name] for name in data.files}
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(str(ROOT / "configs"), version_base=None):
        datamodule = instantiate(compose("eval").data)
    datamodule.setup()
    return {seq.name: seq.load_image(0) for seq in datamodule.split_sequences("val")}


def registrar_name(spec: str) -> str:
    if spec in CLASSICAL:
        return spec
    return read_checkpoint(spec).get("hyper_parameters", {}).get("name", Path(spec).stem)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*", help="usflow checkpoints or weights files")
    parser.add_argument("--classical", nargs="*", default=["farneback", "dis"], choices=list(CLASSICAL))
    parser.add_argument("--frames", choices=("real", "validation"), default="real")
    parser.add_argument("--out", default=None, help="also write the table here (must not exist)")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    if args.out and Path(args.out).exists():
        parser.error(f"--out {args.out}: exists; name a new file")
    torch.set_num_threads(args.threads)
    images = frames(args.frames)
    header = ["registrar", *[f"{c} (mean)" for c in CHECKS], *[f"{c} (worst)" for c in CHECKS]]
    lines = [f"Known-answer checks on {len(images)} {args.frames} frames (px).", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for spec in [*args.classical, *args.checkpoints]:
        net = CLASSICAL[spec]() if spec in CLASSICAL else load_registrar(spec)
        results = [known_motion_checks(net, image) for image in images.values()]
        means = [np.mean([r[c] for r in results]) for c in CHECKS]
        worst = [np.max([r[c] for r in results]) for c in CHECKS]
        lines.append("| " + " | ".join([registrar_name(spec), *(f"{v:.3f}" for v in (*means, *worst))]) + " |")
        print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    print(table)
    if args.out:
        Path(args.out).write_text(table)


if __name__ == "__main__":
    main()
