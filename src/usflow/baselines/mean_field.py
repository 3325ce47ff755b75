"""The image-blind prior: the mean training ground-truth flow at the nearest force.

It never looks at the images, so its row in a table says how much a force-indexed template alone scores; a
registration method is only worth its images by what it gains over this row.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar, check_pair_batch
from usflow.data.datasets import ForcePairDataset, ground_truth_between
from usflow.flow import flow_to_torch

__all__ = ["MeanFieldPrior"]


class MeanFieldPrior(Registrar):
    """``forward(deformed, reference, *, force_reference, force_deformed)`` → the stored mean flow ``(B, 2, H, W)``
    of the force nearest each pair's ``force_deformed`` ``(B,)`` (newtons); the images are only checked for shape.

    Build it with :meth:`fit` (or :meth:`fit_on` from a config). The constructor makes an empty prior of the right
    shape, whose buffers ``forces`` ``(K,)`` and ``mean_flows`` ``(K, 2, H, W)`` a state dict then fills: that is
    how :func:`usflow.registration.load_registrar` rebuilds a weights file. ``reference_force_n``: the reference
    force of the fitted pairs; a pair whose ``force_reference`` is further than ``tolerance_n`` from it is refused.
    """

    conditions = ("force_reference", "force_deformed")

    def __init__(self, *, forces: Sequence[float], image_size: Sequence[int], reference_force_n: float,
                 tolerance_n: float = 1.0):
        super().__init__()
        forces = [float(f) for f in forces]
        if not forces or any(b <= a for a, b in zip(forces, forces[1:])):
            raise ValueError(f"forces: expected a non-empty increasing list of newtons, got {forces}")
        if len(image_size) != 2 or min(image_size) < 1:
            raise ValueError(f"image_size: expected [H, W] in pixels, got {list(image_size)}")
        if tolerance_n < 0:
            raise ValueError(f"tolerance_n: expected >= 0, got {tolerance_n}")
        h, w = (int(s) for s in image_size)
        self.reference_force_n = float(reference_force_n)
        self.tolerance_n = float(tolerance_n)
        self.config = dict(forces=forces, image_size=[h, w], reference_force_n=self.reference_force_n,
                           tolerance_n=self.tolerance_n)
        self.register_buffer("forces", torch.tensor(forces, dtype=torch.float32))
        self.register_buffer("mean_flows", torch.zeros(len(forces), 2, h, w))

    @classmethod
    def fit(cls, dataset: ForcePairDataset, *, resolution_n: float = 0.1, tolerance_n: float = 1.0) -> MeanFieldPrior:
        """The prior of a training :class:`~usflow.data.datasets.ForcePairDataset` (pairs from its spec's
        reference force to many deformed forces): pairs grouped by deformed force rounded to ``resolution_n``,
        each group's ground-truth flows averaged over all pixels (the true flow is defined everywhere; EPE scores
        the pixels whose source is inside the image). Reads the flows only: no images, crops or SIFT maps."""
        if not isinstance(dataset, ForcePairDataset):
            raise ValueError(f"dataset: expected a ForcePairDataset of training pairs, got {type(dataset).__name__}")
        if not dataset.has_flow:
            raise ValueError("dataset: MeanFieldPrior.fit needs ground-truth flows (flows/ in every sequence)")
        if isinstance(dataset.spec.reference_force_n, Sequence):
            raise ValueError(f"dataset: MeanFieldPrior.fit needs pairs from one reference force, got a range "
                             f"{list(dataset.spec.reference_force_n)} N")
        if resolution_n <= 0:
            raise ValueError(f"resolution_n: expected a force step > 0 N, got {resolution_n}")
        sums: dict[int, np.ndarray] = {}
        counts: dict[int, int] = {}
        for s, r, d in tqdm(dataset.pairs, desc="mean-field prior", unit="pair", leave=False, delay=2):
            seq = dataset.sequences[s]
            key = round(float(seq.force_n[d]) / resolution_n)
            flow = ground_truth_between(seq, r, d).astype(np.float64)
            sums[key] = sums.get(key, 0.0) + flow
            counts[key] = counts.get(key, 0) + 1
        keys = sorted(sums)
        prior = cls(forces=[round(k * resolution_n, 6) for k in keys], image_size=sums[keys[0]].shape[:2],
                    reference_force_n=dataset.spec.reference_force_n, tolerance_n=tolerance_n)
        prior.mean_flows.copy_(torch.stack([flow_to_torch((sums[k] / counts[k]).astype(np.float32)) for k in keys]))
        return prior

    @classmethod
    def fit_on(cls, data, *, split: str = "train", **fit_kwargs) -> MeanFieldPrior:
        """:meth:`fit` on ``data.split_dataset(split)``, ``data`` a registration datamodule: how a Hydra config
        builds a fitted prior (``configs/model/mean_field.yaml``)."""
        return cls.fit(data.split_dataset(split), **fit_kwargs)

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None, *,
                force_reference: torch.Tensor, force_deformed: torch.Tensor) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        if flow_init is not None:
            raise ValueError("flow_init: MeanFieldPrior is image-blind and takes no warm start, got one")
        size, fitted = tuple(deformed.shape[-2:]), tuple(self.mean_flows.shape[-2:])
        if size != fitted:
            raise ValueError(f"deformed: MeanFieldPrior was fitted on {fitted[0]}x{fitted[1]} images, "
                             f"got {size[0]}x{size[1]}")
        b = deformed.shape[0]
        f_ref = self._per_pair(force_reference, b, "force_reference")
        f_def = self._per_pair(force_deformed, b, "force_deformed")
        off = (f_ref - self.reference_force_n).abs()
        if bool((off > self.tolerance_n).any()):
            bad = float(f_ref[off.argmax()])
            raise ValueError(f"force_reference: MeanFieldPrior was fitted on pairs from {self.reference_force_n:g} N "
                             f"(±{self.tolerance_n:g} N), got {bad:g} N")
        nearest = (f_def[:, None] - self.forces[None]).abs().argmin(dim=1)
        return self.mean_flows[nearest].to(deformed.device)

    def _per_pair(self, force, b: int, name: str) -> torch.Tensor:
        """``(B,)`` forces (a scalar serves every pair) on the buffers' device."""
        force = torch.as_tensor(force, dtype=torch.float32, device=self.forces.device).reshape(-1)
        if force.numel() not in (1, b):
            raise ValueError(f"{name}: expected one force per pair, shape ({b},), got {force.numel()} values")
        return force.expand(b)
