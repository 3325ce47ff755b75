"""How good a distillation teacher's labels are where its mask keeps them (ground truth; reported only).

    .venv/bin/python bench/teacher_masks.py [--teacher recipe FILE ...] [--pairs 12] [--force 12] [--threads 2]
        [OVERRIDES ...]   (e.g. data.root=DIR; the phantom default's training split otherwise)

SMURF-style distillation (:mod:`usflow.data.teacher`) asks the network for a teacher's flow wherever the teacher's
forward and backward flows agree (:func:`usflow.data.teacher.consistent_pixels`). This prints, per teacher and over
``--pairs`` training pairs 2 N → ``--force`` N spread over the split: the share of pixels the mask keeps, and the
teacher's end-point error against the ground truth where it keeps them and where it drops them. A teacher is
``recipe`` (the recipe's, ``experiment=uraft_distill``'s ``data.teacher``) or a registrar file (a network, a
pipeline, ``usflow.inverse_consistent.InverseConsistent`` saved with ``save_registrar``). Ground truth only
reports here: nothing is chosen by it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from torch.utils.data import Dataset, Subset

from usflow.baselines.base import Registrar
from usflow.data.datasets import ForcePairDataset, PairSpec
from usflow.data.teacher import teacher_labels
from usflow.registration import load_registrar

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def mask_quality(teacher: Registrar, pairs: Dataset) -> dict[str, float]:
    """Over ``pairs`` (items with ``reference``, ``deformed`` ``(1, H, W)`` and the true ``flow`` ``(2, H, W)``):
    ``kept_share`` of the pixels the teacher's mask keeps, and its mean end-point error in px where it keeps them
    (``epe_kept_px``) and drops them (``epe_dropped_px``; NaN when it drops none), pooled over the pixels."""
    errors, kept = [], []
    for label, item in zip(teacher_labels(pairs, teacher, progress=False), (pairs[i] for i in range(len(pairs)))):
        errors.append(torch.linalg.vector_norm(label["teacher_flow"] - item["flow"], dim=0).flatten())
        kept.append(label["teacher_valid"].flatten())
    error, keep = torch.cat(errors), torch.cat(kept)
    return {"kept_share": float(keep.float().mean()), "epe_kept_px": float(error[keep].mean()),
            "epe_dropped_px": float(error[~keep].mean()) if (~keep).any() else float("nan")}


def build_teacher(spec: str) -> Registrar:
    """``recipe``: the recipe's teacher; anything else: a registrar file."""
    if spec != "recipe":
        return load_registrar(spec)
    with initialize_config_dir(str(CONFIGS), version_base=None):
        return instantiate(compose("train", overrides=["experiment=uraft_distill"]).data.teacher)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", nargs="+", default=["recipe"], help="'recipe' or registrar files")
    parser.add_argument("--pairs", type=int, default=12, help="training pairs, spread over the split")
    parser.add_argument("--force", type=float, default=12.0, help="the deformed frame's force, N (the reference: 2 N)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("overrides", nargs="*", help="config overrides of the data, e.g. data.root=DIR")
    args = parser.parse_args()
    missing = [t for t in args.teacher if t != "recipe" and not Path(t).is_file()]
    if missing:
        parser.error(f"--teacher {missing[0]}: no such file (expected 'recipe' or a registrar file)")
    if args.pairs < 1:
        parser.error(f"--pairs: expected at least 1, got {args.pairs}")
    torch.set_num_threads(args.threads)
    with initialize_config_dir(str(CONFIGS), version_base=None):
        data = instantiate(compose("eval", overrides=args.overrides).data)
    data.setup()
    pairs = ForcePairDataset(data.split_sequences("train"), PairSpec(2.0, args.force, 1.0))
    if len(pairs) == 0:
        parser.error(f"--force {args.force:g}: no training pairs 2 N -> {args.force:g} N in the dataset")
    chosen = Subset(pairs, sorted({round(k * (len(pairs) - 1) / max(args.pairs - 1, 1)) for k in range(args.pairs)}))
    print(f"{len(chosen)} training pairs, 2 N -> {args.force:g} N.\n")
    print("| teacher | pixels kept | EPE px where kept | EPE px where dropped |\n|---|---|---|---|")
    for spec in args.teacher:
        q = mask_quality(build_teacher(spec), chosen)
        print(f"| {spec} | {q['kept_share']:.3f} | {q['epe_kept_px']:.3f} | {q['epe_dropped_px']:.3f} |")


if __name__ == "__main__":
    main()
