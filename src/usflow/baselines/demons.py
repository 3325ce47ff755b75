"""SimpleITK Demons registration (symmetric forces or diffeomorphic), in the project's flow convention.

ITK's displacement field ``d`` maps fixed-image points to moving-image points: the moving image
resampled at ``x + d(x)`` matches the fixed one. With ``fixed = deformed`` and ``moving = reference``
that is ``deformed(x) ≈ reference(x + d(x))``; with unit spacing ``d`` is in pixels, (x, y) order.
"""

from __future__ import annotations

import importlib

import numpy as np

from usflow.baselines.base import PairwiseRegistrar

# SimpleITK's filter per variant; SimpleITK is imported when Demons first runs, so usflow imports without it
_FILTERS = {"symmetric": "FastSymmetricForcesDemonsRegistrationFilter", "diffeomorphic": "DiffeomorphicDemonsRegistrationFilter"}


class DemonsRegistrar(PairwiseRegistrar):
    """Multi-resolution Demons: ``variant`` "symmetric" (symmetric forces) or "diffeomorphic"."""

    def __init__(self, *, variant: str = "symmetric", iterations: int = 50, smoothing_sigma: float = 2.0, levels: int = 3):
        super().__init__()
        if variant not in _FILTERS:
            raise ValueError(f"variant: expected one of {', '.join(_FILTERS)}, got {variant!r}")
        if iterations < 1 or levels < 1:
            raise ValueError(f"iterations and levels: expected >= 1, got {iterations} and {levels}")
        self.config = dict(variant=variant, iterations=iterations, smoothing_sigma=smoothing_sigma, levels=levels)

    def register_pair(self, deformed: np.ndarray, reference: np.ndarray, flow_init: np.ndarray | None = None) -> np.ndarray:
        sitk = _simpleitk()
        fixed = sitk.GetImageFromArray(deformed.astype(np.float32) / 255.0)
        moving = sitk.GetImageFromArray(reference.astype(np.float32) / 255.0)
        field = None if flow_init is None else sitk.GetImageFromArray(flow_init.astype(np.float64), isVector=True)
        cfg = self.config
        for level in reversed(range(cfg["levels"])):
            factor = 2**level
            f, m = (sitk.Shrink(img, [factor, factor]) if factor > 1 else img for img in (fixed, moving))
            demons = getattr(sitk, _FILTERS[cfg["variant"]])()
            demons.SetNumberOfIterations(cfg["iterations"])
            demons.SetStandardDeviations(cfg["smoothing_sigma"])
            init = _resample_field(field, f) if field is not None else None
            field = demons.Execute(f, m, init) if init is not None else demons.Execute(f, m)
        return sitk.GetArrayFromImage(field).astype(np.float32)


def _resample_field(field, like):
    """Upsample a coarser SimpleITK displacement field onto the grid of the image ``like`` (physical units carry over)."""
    sitk = _simpleitk()
    return sitk.Resample(field, like, sitk.Transform(), sitk.sitkLinear, 0.0, field.GetPixelID())


def _simpleitk():
    """The SimpleITK module, or a one-line error saying how to get it."""
    try:
        return importlib.import_module("SimpleITK")
    except ImportError:
        raise ImportError("method demons needs SimpleITK: pip install simpleitk") from None
