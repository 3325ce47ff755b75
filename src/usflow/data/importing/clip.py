"""What a reader makes of one scanner file: its frames and the facts the importer needs (:class:`Clip`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Box = tuple[int, int, int, int]  # (x0, y0, x1, y1), pixels, inclusive: DICOM's RegionLocationMin/Max convention


@dataclass
class Clip:
    """One acquisition read from a DICOM file or a video, before it is written to the usflow format.

    Attributes:
        frames: uint8 ``(N, H, W)`` grayscale frames (luma of colour input).
        time_s: ``(N,)`` seconds from the first frame, or ``None`` when the file states no frame time.
        time_source: where ``time_s`` came from ("FrameTime", "FrameTimeVector", "CineRate",
            "RecommendedDisplayFrameRate", "fps", "single_frame", or "unknown").
        pixel_spacing_mm: ``(x, y)`` millimetres per pixel, or ``None`` when unknown.
        spacing_source: where the spacing came from ("ultrasound_region", "PixelSpacing" or "unknown").
        bbox: the B-mode region's bounding box, clipped to the frame; ``None``: the whole frame.
        exclude_boxes: boxes of non-image regions (colour/grey bars, traces) to leave out of the imaging region.
        saturation: uint8 ``(H, W)``: each pixel's smallest colour saturation (max - min channel) over the
            frames, ``None`` for grayscale input. High values: coloured in every frame (burned-in overlays).
        source_facts: facts for dataset.json's ``generator`` (no patient data).
        attributes: facts for sequence.json (no patient data).
    """

    frames: np.ndarray
    time_s: np.ndarray | None
    time_source: str
    pixel_spacing_mm: tuple[float, float] | None
    spacing_source: str
    bbox: Box | None = None
    exclude_boxes: list[Box] = field(default_factory=list)
    saturation: np.ndarray | None = None
    source_facts: dict = field(default_factory=dict)
    attributes: dict = field(default_factory=dict)

    @property
    def size(self) -> tuple[int, int]:
        """``(H, W)``."""
        return int(self.frames.shape[1]), int(self.frames.shape[2])

    def __len__(self) -> int:
        return int(self.frames.shape[0])


class SaturationTracker:
    """Running per-pixel minimum over frames of the colour saturation ``max(R, G, B) - min(R, G, B)``."""

    def __init__(self) -> None:
        self.minimum: np.ndarray | None = None  # uint8 (H, W)

    def update(self, rgb: np.ndarray) -> None:
        """``rgb``: uint8 ``(H, W, 3)`` (any channel order)."""
        saturation = (rgb.max(axis=-1) - rgb.min(axis=-1)).astype(np.uint8)
        self.minimum = saturation if self.minimum is None else np.minimum(self.minimum, saturation)
