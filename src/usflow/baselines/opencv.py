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
        self.config = dict(pyr_scale=pyr_scale, levels=levels, winsize=winsize, iterations=iterations, poly_n=poly_n,
                           poly_sigma=poly_sigma)
        self.params = {**self.config, "flags": 0}  # OpenCV's arguments

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray, flow_init: np.ndarray | None = None) -> np.ndarray:
        if flow_init is None:
            return cv2.calcOpticalFlowFarneback(deformed, reference, None, **self.params).astype(np.float32)
        params = {**self.params, "flags": cv2.OPTFLOW_USE_INITIAL_FLOW}
        return cv2.calcOpticalFlowFarneback(deformed, reference, _writable(flow_init), **params).astype(np.float32)


class DISRegistrar(PairwiseRegistrar):
    """Dense Inverse Search flow (``cv2.DISOpticalFlow``), a fast coarse-to-fine patch method.

    ``finest_scale``: the finest pyramid level searched (``None``: the preset's, 1 = half resolution for
    "medium"; 0 = full resolution). ``variational_alpha`` / ``variational_iterations``: the smoothness
    weight and iterations of DIS's variational refinement (``None``: the preset's, 20 and 5 for "medium").
    A larger weight trades speckle-scale detail for smoothness; started from a good flow it lowers the
    error (docs/registration.md).
    """

    def __init__(
        self,
        *,
        preset: str = "medium",
        finest_scale: int | None = None,
        variational_alpha: float | None = None,
        variational_iterations: int | None = None,
    ):
        super().__init__()
        if preset not in _DIS_PRESETS:
            raise ValueError(f"preset: expected one of {', '.join(_DIS_PRESETS)}, got {preset!r}")
        if finest_scale is not None and finest_scale < 0:
            raise ValueError(f"finest_scale: expected a pyramid level >= 0, got {finest_scale}")
        if variational_alpha is not None and variational_alpha <= 0:
            raise ValueError(f"variational_alpha: expected a weight > 0, got {variational_alpha}")
        if variational_iterations is not None and variational_iterations < 0:
            raise ValueError(f"variational_iterations: expected >= 0, got {variational_iterations}")
        self.preset = preset
        self.config = dict(preset=preset, finest_scale=finest_scale, variational_alpha=variational_alpha,
                           variational_iterations=variational_iterations)

    def _new_dis(self) -> cv2.DISOpticalFlow:
        """OpenCV's DIS with these settings. A DIS object called once with an initial flow keeps using its last
        flow on later calls without one, so every pair gets its own."""
        dis = cv2.DISOpticalFlow_create(_DIS_PRESETS[self.preset])
        if self.config["finest_scale"] is not None:
            dis.setFinestScale(int(self.config["finest_scale"]))
        if self.config["variational_alpha"] is not None:
            dis.setVariationalRefinementAlpha(float(self.config["variational_alpha"]))
        if self.config["variational_iterations"] is not None:
            dis.setVariationalRefinementIterations(int(self.config["variational_iterations"]))
        return dis

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray, flow_init: np.ndarray | None = None) -> np.ndarray:
        initial = None if flow_init is None else _writable(flow_init)  # DIS starts its coarsest scale from it
        return self._new_dis().calc(deformed, reference, initial).astype(np.float32)


class VariationalRefinementRegistrar(PairwiseRegistrar):
    """OpenCV's variational refinement (``cv2.VariationalRefinement``, DIS's last step) alone, at full resolution.

    Minimises ``delta`` · brightness constancy + ``gamma`` · gradient constancy + ``alpha`` · smoothness by
    ``iterations`` fixed-point steps, starting from ``flow_init`` (zero if none); the defaults are OpenCV's.
    It does no search: it only moves a flow that is already close, so it is a last step after a network
    (a pipeline stage, :mod:`usflow.pipeline`), matching the speckle within the flow's basin.
    """

    def __init__(self, *, alpha: float = 20.0, delta: float = 5.0, gamma: float = 10.0, iterations: int = 5):
        super().__init__()
        if min(alpha, delta, gamma) < 0:
            raise ValueError(f"alpha, delta, gamma: expected weights >= 0, got {alpha}, {delta}, {gamma}")
        if iterations < 1:
            raise ValueError(f"iterations: expected >= 1, got {iterations}")
        self.config = dict(alpha=alpha, delta=delta, gamma=gamma, iterations=iterations)
        self._refinement = cv2.VariationalRefinement_create()
        self._refinement.setAlpha(float(alpha))
        self._refinement.setDelta(float(delta))
        self._refinement.setGamma(float(gamma))
        self._refinement.setFixedPointIterations(int(iterations))

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray, flow_init: np.ndarray | None = None) -> np.ndarray:
        flow = np.zeros((*deformed.shape, 2), np.float32) if flow_init is None else _writable(flow_init)
        self._refinement.calc(deformed, reference, flow)  # in place
        return flow


def _writable(flow: np.ndarray) -> np.ndarray:
    """A contiguous float32 copy of an ``(H, W, 2)`` flow: OpenCV refines a given flow in place."""
    return np.array(flow, dtype=np.float32, order="C", copy=True)
