"""Data for force-conditioned synthesis (Phy-UGen, K_const): force-ordered windows with a registrar's flows, and
whole locations with their 2 N / 10 N pair.

The flows are a registrar's (U-RAFT in the thesis, any :class:`~usflow.baselines.base.Registrar` by config), never
the simulator's ground truth: Phy-UGen learns from what a scanner's data would give. They are computed once, at the
dataset's own resolution (where the registrar was trained), then resampled with the images to the synthesis size.
"""

from __future__ import annotations

import logging

import numpy as np
import torch
from torch.utils.data import Dataset
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar
from usflow.data.datasets import ForceSequenceDataset, nearest_frame, ground_truth_between
from usflow.data.format import SequenceInfo
from usflow.flow import flow_to_torch
from usflow.data.resample import resize_flows, resize_images, resize_masks
from usflow.synthesis.location import ForcePair

log = logging.getLogger(__name__)

__all__ = ["registered_flows", "RegisteredWindows", "SynthesisLocations", "location_pair"]


@torch.no_grad()
def registered_flows(registrar: Registrar, images: torch.Tensor, *, batch_size: int = 8) -> torch.Tensor:
    """``images`` ``(T, 1, H, W)`` → ``(T, 2, H, W)``: the registrar's flow of every frame to frame 0
    (``images[t](x) ≈ images[0](x + u_t(x))``); frame 0's is zero by definition."""
    flows = [torch.zeros(1, 2, *images.shape[-2:])]
    for start in range(1, len(images), batch_size):
        deformed = images[start : start + batch_size]
        flows.append(registrar(deformed, images[:1].expand_as(deformed)).float().cpu())
    return torch.cat(flows)


class RegisteredWindows(Dataset):
    """Phy-UGen's training items: each window of ``windows`` (:class:`~usflow.data.datasets.ForceSequenceDataset`)
    at ``image_size`` px, with the registrar's flows from the window's first frame.

    Item: ``images`` ``(T, 1, s, s)`` in [0, 1], ``flows`` ``(T, 2, s, s)`` px (``flows[0]`` zero), ``forces``
    ``(T,)`` N rising, ``sequence``; ``masks`` ``(T, s, s)`` when every sequence has masks.
    """

    def __init__(self, windows: ForceSequenceDataset, registrar: Registrar, *, image_size: int = 128,
                 progress: bool = True):
        registrar = registrar.eval()
        self.items = []
        for index in tqdm(range(len(windows)), desc=f"flows of the windows ({type(registrar).__name__})",
                          disable=not progress):
            item = windows[index]
            images = item["images"].float()
            flows = registered_flows(registrar, images)
            out = {"images": resize_images(images, image_size), "flows": resize_flows(flows, image_size),
                   "forces": item["forces"].float(), "sequence": item["sequence"]}
            if "masks" in item:
                out["masks"] = resize_masks(item["masks"], image_size)
            self.items.append(out)

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict:
        return self.items[index]


def location_pair(item: dict) -> ForcePair:
    """The :class:`~usflow.synthesis.location.ForcePair` of a :class:`SynthesisLocations` item (unbatched)."""
    r, d = int(item["reference_index"]), int(item["deformed_index"])
    masks = item.get("masks")
    return ForcePair(reference=item["images"][r], deformed=item["images"][d], flow=item["flow"],
                     force_reference=float(item["forces"][r]), force_deformed=float(item["forces"][d]),
                     reference_mask=None if masks is None else masks[r], deformed_mask=None if masks is None else masks[d])


class SynthesisLocations(Dataset):
    """One item per location (sequence): every frame in rising force at ``image_size`` px and its 2 N / 10 N pair.

    Item: ``images`` ``(T, 1, s, s)``, ``forces`` ``(T,)``, ``sequence``, ``reference_index`` and ``deformed_index``
    (the frames nearest ``reference_force_n`` and ``deformed_force_n`` within ``tolerance_n``), ``flow``
    ``(2, s, s)`` the registrar's ``u_d,r``; ``masks`` ``(T, s, s)`` and ``gt_flow`` ``(2, s, s)`` (the ground truth
    ``u_d,r``, for the "ground-truth flow scaled" row) when the data has them. A location without frames near both
    forces is left out with a warning.
    """

    def __init__(self, sequences: list[SequenceInfo], registrar: Registrar, *, image_size: int = 128,
                 reference_force_n: float = 2.0, deformed_force_n: float = 10.0, tolerance_n: float = 1.0,
                 progress: bool = True):
        registrar = registrar.eval()
        self.items = []
        for seq in tqdm(sequences, desc=f"locations ({type(registrar).__name__} flows)", disable=not progress):
            forces = seq.require_forces()
            rows = np.argsort(forces, kind="stable")
            r, d = (nearest_frame(forces[rows], f, tolerance_n) for f in (reference_force_n, deformed_force_n))
            if r is None or d is None or d == r:
                log.warning("%s: no frames within %s N of %s N and %s N; location left out", seq.path, tolerance_n,
                            reference_force_n, deformed_force_n)
                continue
            images = torch.from_numpy(np.stack([seq.load_image(i) for i in rows]))[:, None]
            with torch.no_grad():
                flow = registrar(images[d : d + 1], images[r : r + 1]).float().cpu()
            item = {"images": resize_images(images, image_size), "forces": torch.from_numpy(forces[rows].astype(np.float32)),
                    "sequence": seq.name, "reference_index": r, "deformed_index": d,
                    "flow": resize_flows(flow, image_size)[0]}
            if seq.has_masks:
                masks = torch.from_numpy(np.stack([seq.load_mask(i) for i in rows]).astype(np.int64))
                item["masks"] = resize_masks(masks, image_size)
            if seq.has_flow:
                gt = flow_to_torch(ground_truth_between(seq, int(rows[r]), int(rows[d])))[None]
                item["gt_flow"] = resize_flows(gt, image_size)[0]
            self.items.append(item)
        if not self.items:
            raise ValueError(f"no location of {len(sequences)} sequence(s) has frames within {tolerance_n} N of "
                             f"{reference_force_n} N and {deformed_force_n} N")

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict:
        return self.items[index]
