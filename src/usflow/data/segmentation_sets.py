"""The training sets of thesis Table 5.1: real paired scans at 2 N and 10 N, alone or with images at new forces.

A set (:data:`TRAINING_SETS`, chosen by ``data.train_set``) is

- ``d2``, ``d10``: the real 2 N or 10 N images of the paired scans' training split;
- ``d2_d10``: both;
- ``d2_d10_kconst``, ``d2_d10_kvar``: both, with the synthetic images and masks at 4, 6, 8, 12, …, 22 N that
  K_const or K_var made from the same training pairs (``python generate.py dataset=synthetic_kconst|synthetic_kvar``);
- ``d2_d10_elastic``: both, every sample deformed online by MONAI's ``Rand2DElasticd`` with probability
  ``prob`` (the thesis's random elastic baseline): image bilinear, mask nearest;
- ``d2_d10_kvar_flow`` (beyond the thesis): both, with K_var's flow-branch images ``warp(I_2N, u')``, the very
  warp its masks are made with (``generate.py dataset=synthetic_kvar dataset.branch=flow``), where the
  thesis's K_var pairs the image branch's image with that mask.

Every set trains for the same number of steps (the experiment's ``trainer.max_steps``), so a larger set is seen
fewer times, not for longer.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch
from monai.transforms import Rand2DElasticd
from monai.utils import convert_to_tensor
from torch.utils.data import ConcatDataset, Dataset

from usflow.data.datasets import SegmentationDataset
from usflow.data.format import SequenceInfo

__all__ = ["TrainingSet", "TRAINING_SETS", "SYNTHETIC_SETS", "ElasticAugmented", "training_set"]

REAL_FORCES_N = (2.0, 10.0)  # the paired scans' forces
# synthetic set → the generate.py arguments that write it from the paired scans (source=DIR out_dir=DIR besides)
SYNTHETIC_SETS = {"kconst": "dataset=synthetic_kconst dataset.image_size=128",
                  "kvar": "dataset=synthetic_kvar checkpoint=PHYUGEN.ckpt",
                  "kvar_flow": "dataset=synthetic_kvar dataset.branch=flow checkpoint=PHYUGEN.ckpt"}


@dataclass(frozen=True)
class TrainingSet:
    """``real_forces``: which real images (N); ``synthetic``: the synthetic set added (a :data:`SYNTHETIC_SETS` key
    or None);
    ``elastic``: random elastic deformation applied online."""

    real_forces: tuple[float, ...]
    synthetic: str | None = None
    elastic: bool = False


TRAINING_SETS = {
    "d2": TrainingSet((2.0,)),
    "d10": TrainingSet((10.0,)),
    "d2_d10": TrainingSet(REAL_FORCES_N),
    "d2_d10_kconst": TrainingSet(REAL_FORCES_N, synthetic="kconst"),
    "d2_d10_kvar": TrainingSet(REAL_FORCES_N, synthetic="kvar"),
    "d2_d10_elastic": TrainingSet(REAL_FORCES_N, elastic=True),
    "d2_d10_kvar_flow": TrainingSet(REAL_FORCES_N, synthetic="kvar_flow"),
}


class ElasticAugmented(Dataset):
    """``dataset``'s samples (``image`` ``(1, H, W)``, ``mask`` ``(H, W)``), each deformed by one random elastic
    field (MONAI ``Rand2DElasticd`` with ``elastic`` kwargs: ``spacing``, ``magnitude_range``, ``prob``, …), the
    image bilinear and the mask nearest, so both stay aligned. Each draw is seeded from torch's generator, so a
    run seeded by ``train.py seed=`` is reproducible."""

    def __init__(self, dataset: Dataset, **elastic):
        self.dataset = dataset
        self.transform = Rand2DElasticd(keys=("image", "mask"), mode=("bilinear", "nearest"),
                                        padding_mode="reflection", **elastic)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict:
        item = dict(self.dataset[index])
        self.transform.set_random_state(seed=int(torch.randint(2**31 - 1, ())))
        out = self.transform({"image": item["image"], "mask": item["mask"][None].float()})
        item["image"] = convert_to_tensor(out["image"], track_meta=False).float().clamp(0, 1)
        item["mask"] = convert_to_tensor(out["mask"], track_meta=False)[0].round().long()
        return item


def training_set(name: str, real: list[SequenceInfo], synthetic: Mapping[str, list[SequenceInfo] | None], *,
                 image_size: int | None = None, elastic: Mapping | None = None) -> Dataset:
    """The training set ``name`` (a :data:`TRAINING_SETS` key) from the paired scans' training sequences ``real``
    and the synthetic sets' sequences (``synthetic["kconst"]``, ``synthetic["kvar"]``; only the one the set uses
    must be given); ``elastic``: :class:`ElasticAugmented` kwargs for ``d2_d10_elastic``."""
    if name not in TRAINING_SETS:
        raise ValueError(f"train_set: expected one of {', '.join(TRAINING_SETS)}, got {name!r}")
    spec = TRAINING_SETS[name]
    dataset: Dataset = SegmentationDataset(real, image_size=image_size, forces=spec.real_forces)
    if spec.synthetic is not None:
        sequences = synthetic.get(spec.synthetic)
        if not sequences:
            raise ValueError(f"train_set={name}: needs the {spec.synthetic} synthetic set (data.synthetic.{spec.synthetic}=DIR)")
        dataset = ConcatDataset([dataset, SegmentationDataset(sequences, image_size=image_size)])
    if spec.elastic:
        dataset = ElasticAugmented(dataset, **dict(elastic or {}))
    return dataset
