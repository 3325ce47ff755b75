"""Frames of the simulator's force-free video kinds (respiratory motion, needle insertion).

These sequences have no probe force: a frame is an image, its acquisition time and its ground truth to the
first frame. Ground truth is NaN where it is not defined (tissue the first frame does not show, echoes that do
not move with tissue such as reverberations below the pleura, the needle shaft itself).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["VideoFrame"]


@dataclass
class VideoFrame:
    """One frame of a force-free video sequence.

    image: (H, W) uint8 B-mode; flow: (H, W, 2) float32 ground truth from the sequence's first frame to this
    one in the project convention (``image(x) ≈ first.image(x + flow(x))``, channel 0 dx, 1 dy, pixels), NaN in
    both channels where it is not defined; time_s: acquisition time (s); mask: (H, W) uint8 labels or ``None``.
    """

    image: np.ndarray
    flow: np.ndarray
    time_s: float
    mask: np.ndarray | None = None

    @property
    def flow_defined(self) -> np.ndarray:
        """(H, W) bool: pixels whose ground truth is defined (not NaN)."""
        return np.isfinite(self.flow).all(axis=-1)
