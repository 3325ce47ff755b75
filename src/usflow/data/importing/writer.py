"""Write an imported clip as a usflow dataset folder: ``dataset.json`` and one sequence, atomically."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from usflow.data.format import SPLITS, DatasetInfo, new_dataset_folder, write_dataset_info, write_sequence

log = logging.getLogger(__name__)


def write_clip(out_dir: str | Path, frames: np.ndarray, *, name: str, time_s: np.ndarray, pixel_spacing_mm: float,
               generator: dict, attributes: dict, split: str = "test", force_n: np.ndarray | None = None,
               region: np.ndarray | None = None, progress: bool = True) -> Path:
    """Write ``<out_dir>/dataset.json`` and ``<out_dir>/<split>/<name>/`` (frames, meta.csv, region.png,
    sequence.json) atomically (:func:`~usflow.data.format.new_dataset_folder`); return ``out_dir``.

    Args:
        frames: uint8 ``(N, H, W)``.
        time_s: ``(N,)`` seconds.
        force_n: ``(N,)`` newtons (the dataset is then a ``palpation``), or ``None`` (a force-free ``clip``).
        region: bool ``(H, W)``, the imaging region (region.png), or ``None``.

    A non-empty ``out_dir`` is never written into (:class:`FileExistsError`, one line).
    """
    out_dir = Path(out_dir)
    frames = np.asarray(frames)
    if frames.ndim != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"frames: expected uint8 (N, H, W) with N >= 1, got {frames.dtype} {frames.shape}")
    if split not in SPLITS:
        raise ValueError(f"split={split!r}: expected one of {', '.join(SPLITS)}")
    if not name or Path(name).name != name or name.startswith("."):
        raise ValueError(f"name={name!r}: expected a folder name (no path separators, not starting with '.')")
    for label, values in (("time_s", time_s), ("force_n", force_n)):
        if values is not None and np.shape(values) != (len(frames),):
            raise ValueError(f"{label}: expected ({len(frames)},), one per frame, got shape {np.shape(values)}")
    if region is not None and np.shape(region) != frames.shape[1:]:
        raise ValueError(f"region: expected the frames' size {frames.shape[1:]}, got {np.shape(region)}")
    kind = "clip" if force_n is None else "palpation"
    with new_dataset_folder(out_dir) as partial:
        write_dataset_info(partial, DatasetInfo(tuple(int(s) for s in frames.shape[1:]), float(pixel_spacing_mm),
                                                generator, kind=kind))
        images = tqdm(list(frames), desc=f"writing {name}", unit="frame", disable=not progress)
        write_sequence(partial / split / name, images, None if force_n is None else [float(f) for f in force_n],
                       time_s=[float(t) for t in time_s], region=region, attributes=attributes)
    log.info("wrote %d frames (%s) of %s to %s", len(frames), kind, name, out_dir)
    return out_dir
