"""OpenCV optical-flow baselines (Farneback, DIS) in the project's flow convention.

OpenCV's ``calcOpticalFlow*(prev, next)`` returns ``f`` with ``prev(x) ≈ next(x + f(x))``; with
``prev = deformed`` and ``next = reference`` that is exactly ``deformed(x) ≈ reference(x + u(x))``.
"""

from __future__ import annotations

import cv2
import numpy as np

from usflow.baselines.base import PairwiseRegistrar

_DIS_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}


class FarnebackRegistrar(PairwiseRegistrar):
    """Dense Farneback polynomial-expansion flow (``cv2.calcOpticalFlowFarneback``)."""

    def __init__(
        self,
        *,
        pyr_scale: float = 0.5,
        levels: int = 4,
        winsize: int = 21,
        iterations: int = 5,
        poly_n: int = 7,
        poly_sigma: float = 1.5,
    ):
        super().__init__()
        if not 0 < pyr_scale < 1:
            raise ValueError(f"pyr_scale: expected a value in (0, 1), got {pyr_scale}")
        if poly_n not in (5, 7):
            raise ValueError(f"poly_n: OpenCV supports 5 or 7, got {poly_n}")
        self.params = dict(
            pyr_scale=pyr_scale, levels=levels, winsize=winsize, iterations=iterations, poly_n=poly_n,
            poly_sigma=poly_sigma, flags=0,
        )

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray) -> np.ndarray:
        return cv2.calcOpticalFlowFarneback(deformed, reference, None, **self.params).astype(np.float32)


class DISRegistrar(PairwiseRegistrar):
    """Dense Inverse Search flow (``cv2.DISOpticalFlow``), a fast coarse-to-fine patch method."""

    def __init__(self, *, preset: str = "medium"):
        super().__init__()
        if preset not in _DIS_PRESETS:
            raise ValueError(f"preset: expected one of {', '.join(_DIS_PRESETS)}, got {preset!r}")
        self.preset = preset
        self._dis = cv2.DISOpticalFlow_create(_DIS_PRESETS[preset])

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray) -> np.ndarray:
        return self._dis.calc(deformed, reference, None).astype(np.float32)
