"""``usflow.segment``: vessel masks from a trained U-Net (``python train.py model=unet``), in one call.

Labels follow the dataset masks: 0 background, 1 vein, 2 artery (a ``"vessel"``-mode network labels every vessel 1).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from usflow.data.resample import resize_images
from usflow.models.unet import VesselSegmenter
from usflow.registration import MIN_SIDE, as_unit_float
from usflow.torch_files import describe_torch_file, load_state_dict_exactly, load_torch_file

__all__ = ["segment", "segment_batch", "load_segmenter"]


def segment(image: np.ndarray, checkpoint: str | Path, region: np.ndarray | None = None) -> np.ndarray:
    """Vessel labels ``(H, W)`` uint8 of one grayscale image ``(H, W)``, uint8 (0–255) or float in [0, 1].

    ``checkpoint``: a segmentation training checkpoint (``checkpoints/best.ckpt`` of ``train.py model=unet``).
    The image is resampled to the height the network was trained at and the labels back to the image's size.
    ``region``: the imaging region ``(H, W)`` (bool; e.g. the sector of a real scanner's frame); labels outside
    it are 0. Bad input (NaN, an empty or 3-D image, a region of another shape, a file that is not a segmentation
    checkpoint) is a one-line error naming the argument."""
    arr = as_unit_float(image, "image", batch=False)
    if region is not None:
        region = np.asarray(region)
        if region.shape != arr.shape or region.dtype != bool:
            raise ValueError(f"region: expected a bool mask of the image's shape {arr.shape}, "
                             f"got {region.dtype} {region.shape}")
    return _segment(arr[None], checkpoint, None if region is None else region[None], "image")[0]


def segment_batch(images: np.ndarray, checkpoint: str | Path, regions: np.ndarray | None = None) -> np.ndarray:
    """:func:`segment` of ``images`` ``(N, H, W)`` (``regions`` ``(N, H, W)`` bool or None) → ``(N, H, W)`` uint8."""
    arr = as_unit_float(images, "images")
    if regions is not None:
        regions = np.asarray(regions)
        if regions.shape != arr.shape or regions.dtype != bool:
            raise ValueError(f"regions: expected bool masks of the images' shape {arr.shape}, "
                             f"got {regions.dtype} {regions.shape}")
    return _segment(arr, checkpoint, regions, "images")


def _segment(arr: np.ndarray, checkpoint: str | Path, regions: np.ndarray | None, name: str) -> np.ndarray:
    """:func:`segment_batch` of validated float32 images ``(N, H, W)`` and bool ``regions`` (or None); ``name``: the
    argument that gave the images."""
    if min(arr.shape[1:]) < MIN_SIDE:
        raise ValueError(f"{name}: expected images of at least {MIN_SIDE} px per side, got {arr.shape[1:]}")
    net, height = load_segmenter(checkpoint)
    x = torch.from_numpy(arr)[:, None]
    with torch.no_grad():
        logits = net(x if height is None else resize_images(x, height))
        if logits.shape[-2:] != x.shape[-2:]:  # back to the image's grid: logits bilinear, then the labels
            logits = F.interpolate(logits, size=x.shape[-2:], mode="bilinear", align_corners=False)
    out = logits.argmax(dim=1).numpy().astype(np.uint8)
    return out if regions is None else np.where(regions, out, 0).astype(np.uint8)


def load_segmenter(checkpoint: str | Path) -> tuple[VesselSegmenter, int | None]:
    """The trained network of a segmentation checkpoint in eval mode, and the image height it was trained at
    (``None``: as stored, not recorded). Read once per file version."""
    path = Path(checkpoint)
    return _load(path, path.stat().st_mtime_ns if path.is_file() else None)


@lru_cache(maxsize=4)
def _load(path: Path, mtime_ns: int | None) -> tuple[VesselSegmenter, int | None]:
    ckpt = load_torch_file(path, argument="checkpoint", expected="a usflow segmentation checkpoint")
    record = ckpt.get("segmenter") if isinstance(ckpt, dict) else None
    if not isinstance(record, dict) or "state_dict" not in ckpt:
        raise ValueError(f"checkpoint={path}: not a usflow segmentation checkpoint; expected 'segmenter' and "
                         f"'state_dict' entries (train one with python train.py model=unet), got {describe_torch_file(ckpt)}")
    try:
        net = VesselSegmenter(**record.get("kwargs", {}))
    except (TypeError, ValueError) as err:  # a record of another usflow version, or edited by hand
        raise ValueError(f"checkpoint={path}: its 'segmenter' record does not build a VesselSegmenter "
                         f"({str(err).splitlines()[0]})") from None
    state = {k.removeprefix("net."): v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    load_state_dict_exactly(net, state, argument="checkpoint", path=path, expected="the VesselSegmenter it records")
    return net.eval(), record.get("image_size")
