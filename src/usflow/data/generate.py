"""Write phantom-simulator datasets in the usflow format (``generate.py`` and the default dataset)."""

from __future__ import annotations

import dataclasses
import logging
import shutil
from pathlib import Path

from tqdm.auto import tqdm

from usflow.data.format import DatasetInfo, write_dataset_info, write_sequence

log = logging.getLogger(__name__)

KINDS = ("palpation", "scanning")


def split_counts(n_sequences: int, fractions: dict[str, float]) -> dict[str, int]:
    """Sequences per split (splits are by sequence = location, never by frame); every split gets ≥ 1."""
    if n_sequences < len(fractions):
        raise ValueError(f"n_sequences={n_sequences}: need at least one sequence per split ({', '.join(fractions)})")
    total = sum(fractions.values())
    counts = {name: max(1, int(round(n_sequences * f / total))) for name, f in fractions.items()}
    first = next(iter(counts))
    counts[first] += n_sequences - sum(counts.values())  # the first split (train) absorbs rounding
    if counts[first] < 1:
        raise ValueError(f"n_sequences={n_sequences} is too small for split fractions {fractions}")
    return counts


def generate_dataset(
    out_dir: str | Path,
    *,
    kind: str = "palpation",
    n_sequences: int = 25,
    image_size: int = 256,
    seed: int = 0,
    splits: dict[str, float] | None = None,
    sequence_kwargs: dict | None = None,
    progress: bool = True,
) -> Path:
    """Simulate ``n_sequences`` locations and write them under ``out_dir``.

    Each sequence ``i`` uses simulator seed ``seed * 100003 + i`` (one anatomy per location), so the
    dataset is reproducible from ``seed``. ``out_dir`` must not exist or be empty: nothing is
    overwritten. The dataset is written to ``<out_dir>.partial`` and renamed when complete, so an
    interrupted run never leaves a half dataset that looks whole. Returns ``out_dir``.
    """
    from usflow.sim import PhantomConfig, simulate_palpation, simulate_scanning

    if kind not in KINDS:
        raise ValueError(f"kind={kind!r}: expected one of {', '.join(KINDS)}")
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise FileExistsError(f"out_dir={out_dir}: exists and is not empty; choose a new folder")
    counts = split_counts(n_sequences, splits or {"train": 0.72, "val": 0.12, "test": 0.16})
    simulate = simulate_palpation if kind == "palpation" else simulate_scanning
    config = PhantomConfig(image_size=image_size)
    partial = out_dir.with_name(out_dir.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    write_dataset_info(
        partial,
        DatasetInfo(
            image_size=(image_size, image_size),
            pixel_spacing_mm=config.pixel_spacing_mm,
            generator={
                "name": "usflow.sim",
                "kind": kind,
                "seed": seed,
                "n_sequences": n_sequences,
                "splits": counts,
                "sequence_kwargs": sequence_kwargs or {},
                "config": dataclasses.asdict(config),
            },
        ),
    )
    names = [(split, k) for split, n in counts.items() for k in range(n)]
    bar = tqdm(names, desc=f"simulating {kind} dataset", unit="seq", disable=not progress)
    for index, (split, _) in enumerate(bar):
        sequence = simulate(seed * 100003 + index, config, **(sequence_kwargs or {}))
        frames = sequence.frames
        write_sequence(
            partial / split / f"{kind}_{index:04d}",
            [f.image for f in frames],
            [float(f.force_n) for f in frames],
            time_s=[float(f.time_s) for f in frames],
            probe_x_mm=[float(f.probe_x_mm) for f in frames],
            masks=[f.mask for f in frames],
            flows=[f.flow for f in frames],
        )
    if out_dir.exists():
        out_dir.rmdir()  # empty, checked above
    partial.rename(out_dir)
    log.info("wrote %d %s sequences (%s) to %s", n_sequences, kind, counts, out_dir)
    return out_dir


def ensure_dataset(root: str | Path, **generate_kwargs) -> Path:
    """Return ``root`` if it holds a dataset, else generate one there (the phantom default on first use)."""
    root = Path(root)
    if (root / "dataset.json").is_file():
        return root
    log.info("no dataset at %s: generating the phantom default (%s)", root, generate_kwargs)
    return generate_dataset(root, **generate_kwargs)

