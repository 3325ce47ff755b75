"""Synthetic force datasets: K_const or K_var images and masks at new forces, from every 2 N / 10 N pair of a source
dataset, written in the usflow format (``python generate.py dataset=synthetic_kconst|synthetic_kvar ...``).

Each source location becomes one palpation sequence of the generated frames (meta.csv ``frame,force_n``, masks when
the source has them) in the same split, so that the segmentation datamodule reads it like any force dataset.
``dataset.json`` records the generator, the source folder, the registrar and checkpoint; ``sequence.json`` the source
location and its pair's forces. Nothing is written over an existing folder; the write is atomic.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar
from usflow.data.format import DatasetInfo, new_dataset_folder, read_dataset, require_new_folder, write_dataset_info, write_sequence
from usflow.data.synthesis import SynthesisLocations, location_pair

log = logging.getLogger(__name__)

__all__ = ["EXPORT_FORCES", "export_synthetic"]

EXPORT_FORCES = (4.0, 6.0, 8.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0)  # the forces between and beyond the pair


def export_synthetic(out_dir: str | Path, source: str | Path, generator, registrar: Registrar, *,
                     splits: Sequence[str] = ("train",), forces: Sequence[float] = EXPORT_FORCES,
                     image_size: int | None = None, pair: dict | None = None, record: dict | None = None,
                     progress: bool = True) -> Path:
    """Write ``generator``'s images (K_const or K_var: a ``generate(pair, forces)`` object) at ``forces`` from every
    location of ``splits`` of the dataset ``source`` to ``out_dir``; return it. ``registrar`` gives the pairs' flows;
    ``image_size`` (None: the source's) the resolution; ``pair``: :class:`~usflow.data.synthesis.SynthesisLocations`
    force kwargs; ``record``: extra facts for dataset.json (e.g. the checkpoint)."""
    out_dir = Path(out_dir)
    require_new_folder(out_dir)  # before the registrar's flows are computed
    dataset = read_dataset(source)
    size = int(image_size or dataset.info.image_size[0])
    spacing = dataset.info.pixel_spacing_mm * dataset.info.image_size[0] / size
    generator_record = {"name": "usflow.synthesis", "method": generator.name, "source": str(Path(source).resolve()),
                        "registrar": type(registrar).__name__, "forces_n": [float(f) for f in forces],
                        "splits": list(splits), **(record or {})}
    with new_dataset_folder(out_dir) as partial:
        write_dataset_info(partial, DatasetInfo((size, size), spacing, generator_record, kind="palpation"))
        for split in splits:
            locations = SynthesisLocations(dataset.split(split), registrar, image_size=size, progress=progress,
                                           **(pair or {}))
            for index in tqdm(range(len(locations)), desc=f"{generator.name}: {split}", disable=not progress):
                item = locations[index]
                start = location_pair(item)
                synthesis = generator.generate(start, forces)
                write_sequence(
                    partial / split / item["sequence"],
                    [_uint8(image[0]) for image in synthesis.images],
                    [float(f) for f in synthesis.forces],
                    masks=None if synthesis.masks is None else [m.numpy().astype(np.uint8) for m in synthesis.masks],
                    attributes={"source_sequence": item["sequence"], "force_reference_n": start.force_reference,
                                "force_deformed_n": start.force_deformed, "method": generator.name},
                )
    log.info("wrote %s images of %s to %s", generator.name, source, out_dir)
    return out_dir


def _uint8(image) -> np.ndarray:
    return (image.clamp(0, 1).numpy() * 255).round().astype(np.uint8)
