"""The imaging-region mask of a clip: which pixels show the B-mode image (region.png of the usflow format).

The rule, kept simple (every threshold is on the 0..255 scale and is a keyword of :func:`imaging_region`):

1. Start from the B-mode region's bounding box (DICOM's Sequence of Ultrasound Regions; the whole frame when the
   file has none) and leave out the boxes of non-image regions (grey/colour bars, ECG and Doppler traces).
2. Annotations are left out: pixels **coloured in every frame** (saturation ``max(R,G,B) - min(R,G,B)`` at least
   ``saturation_level`` in every frame: burned-in coloured text, markers, colour bars; colour Doppler that is there
   in every frame too) and, in a clip whose frames change, pixels that **never change** (range over the frames at
   most ``static_tolerance``) **while bright** (at least ``bright_level`` in every frame: burned-in white text,
   calipers, scale ticks). The annotation pixels are grown by ``grow_px`` to take their anti-aliased edges.
3. The image is the largest connected part of what is left that is **ever brighter than the background** (plus
   ``noise_level``): the sector or rectangle; text and specks outside it are separate parts. The background is the
   most common value of at most ``dark_level`` on the box's border in the brightest-frame projection (0 when no
   border pixel is that dark: the image fills the box), so an anechoic lumen one grey level above a black
   background is image. Its holes are filled (dark lumens, shadows inside the sector are part of the image) and
   the annotations of step 2 are taken out again.

A clip whose every pixel is dark everywhere gets the step-1 box alone.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import ndimage

from .clip import Box

log = logging.getLogger(__name__)


def box_mask(size: tuple[int, int], bbox: Box | None, exclude: list[Box] = ()) -> np.ndarray:
    """bool ``(H, W)``: inside ``bbox`` (inclusive; ``None``: the whole frame) and outside every ``exclude`` box."""
    h, w = size
    mask = np.zeros((h, w), bool)
    if bbox is None:
        mask[:] = True
    else:
        x0, y0, x1, y1 = bbox
        mask[y0:y1 + 1, x0:x1 + 1] = True
    for x0, y0, x1, y1 in exclude:
        mask[y0:y1 + 1, x0:x1 + 1] = False
    return mask


def annotation_mask(frames: np.ndarray, saturation: np.ndarray | None = None, *, saturation_level: int = 48,
                    bright_level: int = 160, static_tolerance: int = 2, grow_px: int = 1) -> np.ndarray:
    """bool ``(H, W)``: burned-in annotations (step 2 of the module's rule).

    Args:
        frames: uint8 ``(N, H, W)`` grayscale frames.
        saturation: uint8 ``(H, W)``: each pixel's smallest saturation over the frames (``None``: grayscale input).
    """
    frames = np.asarray(frames)
    if frames.ndim != 3:
        raise ValueError(f"frames: expected (N, H, W), got shape {frames.shape}")
    annotations = np.zeros(frames.shape[1:], bool)
    if saturation is not None:
        annotations |= np.asarray(saturation) >= saturation_level
    if len(frames) > 1:
        low, high = frames.min(axis=0), frames.max(axis=0)
        static = (high.astype(np.int16) - low) <= static_tolerance
        if static.all():
            log.info("all frames are identical: static annotations cannot be told from the image")
        else:
            annotations |= static & (low >= bright_level)
    if grow_px > 0 and annotations.any():
        annotations = ndimage.binary_dilation(annotations, iterations=grow_px)
    return annotations


def background_level(projection: np.ndarray, allowed: np.ndarray, *, dark_level: int = 8) -> int:
    """The background's grey level: the most common value ``<= dark_level`` of ``projection`` (uint8 ``(H, W)``)
    on the border of ``allowed`` (bool ``(H, W)``); 0 when no border pixel is that dark."""
    border = allowed & ~ndimage.binary_erosion(allowed, border_value=0)
    values = projection[border]
    values = values[values <= dark_level]
    return int(np.bincount(values).argmax()) if values.size else 0


def imaging_region(frames: np.ndarray, *, bbox: Box | None = None, exclude_boxes: list[Box] = (),
                   saturation: np.ndarray | None = None, noise_level: int = 0, dark_level: int = 8,
                   saturation_level: int = 48, bright_level: int = 160, static_tolerance: int = 2,
                   grow_px: int = 1) -> np.ndarray:
    """The imaging region, bool ``(H, W)`` (True on B-mode image pixels), by the module's rule.

    Args:
        frames: uint8 ``(N, H, W)`` grayscale frames.
        bbox: the B-mode region ``(x0, y0, x1, y1)``, inclusive; ``None``: the whole frame.
        exclude_boxes: boxes of non-image regions to leave out.
        saturation: uint8 ``(H, W)``, each pixel's smallest colour saturation over the frames (``None``: grayscale).
    """
    frames = np.asarray(frames)
    if frames.ndim != 3 or frames.dtype != np.uint8:
        raise ValueError(f"frames: expected uint8 (N, H, W), got {frames.dtype} {frames.shape}")
    allowed = box_mask(frames.shape[1:], bbox, list(exclude_boxes))
    annotations = annotation_mask(frames, saturation, saturation_level=saturation_level, bright_level=bright_level,
                                  static_tolerance=static_tolerance, grow_px=grow_px)
    projection = frames.max(axis=0)
    threshold = background_level(projection, allowed, dark_level=dark_level) + noise_level
    labels, n = ndimage.label(allowed & ~annotations & (projection > threshold))
    if n == 0:
        log.warning("no pixel is brighter than the background (%d) in any frame: the imaging region is the B-mode "
                    "box alone", threshold)
        return allowed
    sizes = np.bincount(labels.ravel())[1:]
    image = ndimage.binary_fill_holes(labels == 1 + int(np.argmax(sizes)))
    return image & allowed & ~annotations
