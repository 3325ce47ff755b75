"""One phantom location and its frames: :class:`PhantomScene` renders B-mode, masks and ground-truth flow.

A location (seed) draws its anatomy (:mod:`~usflow.sim.anatomy`) and its mechanics, probe contact and
palpation position (:mod:`~usflow.sim.location`). A frame at probe force ``F`` and lateral probe position ``p``
is made by

1. inverting the pose's forward map on the pixel grid, ``X = φ_{F,p}⁻¹(x)`` (body point seen at pixel x);
2. tissue labels ``anatomy(X)`` → vessel mask and the attenuation along each beam;
3. ground truth ``u(x) = φ_ref(X) − x`` (pixels): where the pixel's tissue was in the reference frame,
   so ``image(x) ≈ reference.image(x + u(x))`` — the project's flow convention (:mod:`usflow.flow`);
4. moving the scene's fixed scatterers with ``φ_{F,p}`` in the plane and out of it (the squeezed tissue's
   elevational share of the incompressible volume change, ``z ↦ z (1 + (1 − ν_lat) ε)``, and the probe's
   elevational drift, ``location.elevation_drift_mm_per_n · F``, plus any ``elevation_mm``), weighting each
   diffuse scatterer by the elevational beam ``exp(−z²/2σ_e²)`` and forming the B-mode image
   (:mod:`usflow.sim.bmode`). The ground truth is the in-plane motion; the elevational motion shows only as
   speckle decorrelation.

Tissue that is outside the reference image in the reference frame (pushed up from below the image by the
compression, or entering from the side while scanning) has ``x + u(x)`` outside the image:
:attr:`SimFrame.inside_reference` marks the pixels whose ground truth lands inside it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache, partial
from numbers import Integral

import numpy as np

from usflow.flow import source_inside
from usflow.sim.anatomy import Anatomy, generate_anatomy
from usflow.sim.bmode import BModeImager
from usflow.sim.config import PhantomConfig
from usflow.sim.deformation import Deformation, build_deformation
from usflow.sim.echoes import ElevationBeam, splat_scatterer_echoes
from usflow.sim.location import Location, draw_location
from usflow.sim.scatterers import ScattererField, generate_scatterers
from usflow.sim.tissue import TissueType

__all__ = ["SimFrame", "PhantomScene"]

_MASK_OF_TISSUE = np.zeros(len(TissueType), dtype=np.uint8)
_MASK_OF_TISSUE[TissueType.VEIN] = 1
_MASK_OF_TISSUE[TissueType.ARTERY] = 2


@dataclass
class SimFrame:
    """One simulated frame.

    image: (H, W) uint8 B-mode; mask: (H, W) uint8, 0 background, 1 vein lumen, 2 artery lumen (lumen only,
    the wall excluded); flow: (H, W, 2) float32 ground truth from the reference frame to this frame
    (``image(x) ≈ reference.image(x + flow(x))``, channel 0 dx, 1 dy, pixels); force_n: probe force (N);
    time_s: acquisition time (s); probe_x_mm: lateral probe position (mm).
    """

    image: np.ndarray
    mask: np.ndarray
    flow: np.ndarray
    force_n: float
    time_s: float
    probe_x_mm: float

    @property
    def inside_reference(self) -> np.ndarray:
        """(H, W) bool: pixels whose ground truth ``x + flow(x)`` lies inside the reference image (its pixel
        area, ``[-0.5, W - 0.5] × [-0.5, H - 0.5]``); the others show tissue the reference frame did not
        image (pushed up from below, or entering from the side while scanning)."""
        return source_inside(self.flow, margin=0.5)


class PhantomScene:
    """One random location: anatomy, mechanics and probe contact (:attr:`location`), and its fixed scatterer
    field, seeded.

    ``render`` is a pure function of its arguments (same arguments → identical arrays, in any call order);
    deformations of recent poses are cached. A probe position of ``None`` is the location's palpation position
    ``location.palpation_x_mm``.
    """

    def __init__(self, seed: int, config: PhantomConfig = PhantomConfig()):
        if not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        if not isinstance(config, PhantomConfig):
            raise ValueError(f"config must be a PhantomConfig, got {type(config).__name__}")
        self.seed = int(seed)
        self.config = config
        self.location: Location = draw_location(self.seed, config)
        self.anatomy: Anatomy = generate_anatomy(self.seed, config, self.location.palpation_x_mm)
        self.scatterers: ScattererField = generate_scatterers(self.anatomy, config, self.seed)
        self.imager = BModeImager(config)
        n, dx = config.image_size, config.pixel_spacing_mm
        centres = (np.arange(n) + 0.5) * dx
        self._pixel_x = np.tile(centres - config.field_of_view_mm / 2, n)  # raster order, mm
        self._pixel_y = np.repeat(centres, n)
        self._deformation = lru_cache(maxsize=4)(partial(build_deformation, self.anatomy, config, self.location))

    def deformation(self, force_n: float, probe_x_mm: float | None = None) -> Deformation:
        """The forward map ``φ`` (body mm → probe-frame mm) of a pose, validated."""
        return self._deformation(*self._check_pose(force_n, probe_x_mm, "force_n", "probe_x_mm"))

    def render(self, force_n: float, probe_x_mm: float | None = None, *,
               reference: tuple[float, float | None] = (2.0, None), time_s: float = 0.0, elevation_mm: float = 0.0,
               timings: dict[str, float] | None = None) -> SimFrame:
        """B-mode, mask and GT flow at probe force force_n (N) and lateral probe position probe_x_mm (mm),
        flow relative to the frame at reference=(force_n, probe_x_mm).

        time_s: acquisition time (s), stored in the frame; with the pose it seeds the frame's electronic noise.
        elevation_mm: an elevational offset of the probe (mm) on top of its force drift, within
        ``±config.elevation_margin_mm``; it changes the speckle, not the in-plane ground truth.
        timings: if a dict is given, the seconds spent in each stage are added to it (``bench/bench_sim.py``).
        """
        pose = self._check_pose(force_n, probe_x_mm, "force_n", "probe_x_mm")
        if not (isinstance(reference, (tuple, list)) and len(reference) == 2):
            raise ValueError(f"reference must be a (force_n, probe_x_mm) pair, got {reference!r}")
        ref_pose = self._check_pose(reference[0], reference[1], "reference force", "reference probe_x")
        time_s = _as_float(time_s, "time_s")
        if not math.isfinite(time_s):
            raise ValueError(f"time_s must be finite, got {time_s}")
        elevation_mm = self._check_elevation(elevation_mm)
        lap = _StageClock(timings)
        n, dx = self.config.image_size, self.config.pixel_spacing_mm
        phi, ref = self._deformation(*pose), self._deformation(*ref_pose)
        lap("deformation")
        body_x, body_y = phi.inverse(self._pixel_x, self._pixel_y)
        lap("inverse map")
        labels = self.anatomy.labels(body_x, body_y).reshape(n, n)
        mask = _MASK_OF_TISSUE[labels]
        lap("labels and mask")
        if pose == ref_pose:
            flow = np.zeros((n, n, 2), dtype=np.float32)
        else:
            ref_x, ref_y = ref.forward(body_x, body_y)
            flow = np.stack(((ref_x - self._pixel_x) / dx, (ref_y - self._pixel_y) / dx), axis=-1)
            flow = flow.reshape(n, n, 2).astype(np.float32)
        lap("ground-truth flow")
        iq = self._echo(phi, body_x, elevation_mm, lap)
        image, _ = self.imager.bmode(iq, labels, self.imager.noise(self._noise_rng(pose, time_s)))
        lap("noise, TGC, log compression")
        return SimFrame(image, mask, flow, pose[0], time_s, pose[1])

    def echo(self, force_n: float, probe_x_mm: float | None = None, *, elevation_mm: float = 0.0) -> np.ndarray:
        """The beamformed echo ``(H, W)`` complex64 of a pose, before attenuation, noise and envelope detection
        (muscle intensity 1): what the elevational beam and the scatterers' motion make of the speckle."""
        phi = self._deformation(*self._check_pose(force_n, probe_x_mm, "force_n", "probe_x_mm"))
        elevation_mm = self._check_elevation(elevation_mm)
        body_x, _ = phi.inverse(self._pixel_x, self._pixel_y)
        return self._echo(phi, body_x, elevation_mm, _StageClock(None))

    def _echo(self, phi: Deformation, body_x: np.ndarray, elevation_mm: float, lap: "_StageClock") -> np.ndarray:
        """IQ of the scatterers that can reach the image (:meth:`_scatterer_window`)."""
        window = self._scatterer_window(body_x)
        location = self.location
        beam = ElevationBeam(self.config.elevation_sigma_mm,
                             location.elevation_drift_mm_per_n * phi.force_n + elevation_mm, 1.0 - location.lateral_bulge)
        grid = splat_scatterer_echoes(phi, window, beam, self.imager)
        lap("scatterer motion and splatting")
        iq = self.imager.convolve(grid)
        lap("PSF convolution")
        return iq

    def scatterers_in_view(self, force_n: float, probe_x_mm: float | None = None) -> tuple[np.ndarray, ...]:
        """``(x, y, z, amplitude)`` views of the scatterers a frame of this pose moves and splats."""
        phi = self._deformation(*self._check_pose(force_n, probe_x_mm, "force_n", "probe_x_mm"))
        return self._scatterer_window(phi.inverse(self._pixel_x, self._pixel_y)[0])

    def _scatterer_window(self, body_x: np.ndarray) -> tuple[np.ndarray, ...]:
        """The scatterers whose body x lies within the pixels' body x ``(H·W,)`` mm, plus the PSF's reach."""
        margin = 2.0 * self.imager.psf.pad * self.config.pixel_spacing_mm + 0.5  # mm
        return self.scatterers.window(body_x.min() - margin, body_x.max() + margin)

    def _check_elevation(self, elevation_mm) -> float:
        elevation_mm = _as_float(elevation_mm, "elevation_mm")
        margin = self.config.elevation_margin_mm
        if not abs(elevation_mm) <= margin:
            raise ValueError(f"elevation_mm must be within ±{margin:.2f} mm (PhantomConfig.elevation_margin_mm), got {elevation_mm}")
        return elevation_mm

    def _check_pose(self, force_n, probe_x_mm, force_name: str, probe_name: str) -> tuple[float, float]:
        if probe_x_mm is None:
            probe_x_mm = self.location.palpation_x_mm
        force, probe_x = _as_float(force_n, force_name), _as_float(probe_x_mm, probe_name)
        f_max, extent = self.config.max_force_n, self.config.lateral_extent_mm
        if not (math.isfinite(force) and 0.0 <= force <= f_max):
            raise ValueError(f"{force_name} must be in [0, {f_max}] N (PhantomConfig.max_force_n), got {force_n}")
        if not (math.isfinite(probe_x) and abs(probe_x) <= extent):
            raise ValueError(f"{probe_name} must be in [-{extent}, {extent}] mm (PhantomConfig.lateral_extent_mm), got {probe_x_mm}")
        return force + 0.0, probe_x + 0.0  # + 0.0 folds -0.0 into 0.0 (same pose, same noise)

    def _noise_rng(self, pose: tuple[float, float], time_s: float) -> np.random.Generator:
        words = np.array([*pose, time_s], dtype=np.float64).view(np.uint32).tolist()
        return np.random.Generator(np.random.SFC64(np.random.SeedSequence([self.seed, 0x401E, *words])))


def _as_float(value, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None


class _StageClock:
    """``lap(name)`` adds the seconds since the previous lap to ``timings[name]`` (no-op without a dict)."""

    def __init__(self, timings: dict[str, float] | None):
        self.timings = timings
        self.last = time.perf_counter()

    def __call__(self, name: str) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            self.timings[name] = self.timings.get(name, 0.0) + now - self.last
            self.last = now
