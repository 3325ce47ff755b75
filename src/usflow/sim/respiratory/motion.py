"""Motion of a respiratory clip: the chest-wall displacement field, the sliding along the interface and the
elevational drift (:class:`_Motion`), the breath schedule ``b(t)`` (:class:`_Breathing`), and their random
drawing per seed. The maps that apply them are :mod:`~usflow.sim.respiratory.maps`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class _Motion:
    """Motion field of one clip at breathing level 1.

    field: (10,) float64 ``[a_x, a_y, L, W, c_x1, c_x2, c_x3, c_y1, c_y2, c_y3]`` of the chest-wall displacement
    (:func:`~usflow.sim.respiratory.maps.wall_point`, mm); slide_mm: sliding ``S`` of the lung / liver along the
    interface; elevation_breath_mm: ``E``; drift_mm, drift_period_s, drift_phase: the slow elevational drift
    ``drift_mm · sin(2π t / drift_period_s + drift_phase)``.
    """

    field: np.ndarray
    slide_mm: float
    elevation_breath_mm: float
    drift_mm: float
    drift_period_s: float
    drift_phase: float

    def drift(self, time_s: float) -> float:
        """Elevational offset (mm) of the imaging plane at ``time_s``, the same for every scatterer."""
        return self.drift_mm * math.sin(2 * math.pi * time_s / self.drift_period_s + self.drift_phase)


def draw_motion(rng: np.random.Generator, view: str, depth_mm: float, half_width_mm: float) -> _Motion:
    """Random motion of one clip whose interface lies ``depth_mm`` deep, for ``|X| <= half_width_mm``."""
    a_y = -rng.uniform(0.6, 1.2)
    a_x = rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.4) * -a_y
    modulation = []
    for _ in range(2):  # lateral and axial: Chebyshev coefficients with |m(X) − 1| <= β, β in [0.1, 0.25]
        c = rng.normal(size=3)
        modulation.extend(c * rng.uniform(0.1, 0.25) / np.abs(c).sum())
    field = np.array([a_x, a_y, rng.uniform(0.5, 0.8) * depth_mm, half_width_mm + 5.0, *modulation])
    slide = math.copysign(rng.uniform(0.3, 0.8) if view == "lung" else rng.uniform(0.3, 0.6), a_x) * -a_y
    return _Motion(field, slide, rng.uniform(0.1, 0.3), rng.uniform(0.2, 0.5), rng.uniform(20.0, 60.0),
                   rng.uniform(0.0, 2 * np.pi))


@dataclass(frozen=True)
class _Breathing:
    """Breath schedule: breath ``k`` starts at ``starts_s[k]`` (end-expiration, ``starts_s[0] = 0``), lasts
    ``durations_s[k]`` and peaks at ``amplitudes[k]``; inhalation takes ``inhale_fraction`` of it; its level is
    ``amplitude · sin(π w)^(2·sharpness)``, ``w`` the breath's phase warped so that it peaks at
    ``inhale_fraction``. All arrays (K,) float64."""

    starts_s: np.ndarray
    durations_s: np.ndarray
    amplitudes: np.ndarray
    inhale_fraction: float
    sharpness: int

    def cycles(self, time_s: np.ndarray) -> np.ndarray:
        """Breaths completed since t = 0 (breath index plus the phase in [0, 1) of the current one)."""
        k = np.searchsorted(self.starts_s, time_s, side="right") - 1
        return k + (time_s - self.starts_s[k]) / self.durations_s[k]

    def level(self, time_s: float) -> float:
        """Breathing level ``b(t)`` (0 at end-expiration, ``amplitudes[k]`` at peak inhalation)."""
        cycles = float(self.cycles(np.array([time_s]))[0])
        k, phase = int(cycles), cycles - int(cycles)
        r = self.inhale_fraction
        w = phase / (2 * r) if phase < r else 0.5 + (phase - r) / (2 * (1 - r))
        return float(self.amplitudes[k] * math.sin(math.pi * w) ** (2 * self.sharpness))


def draw_breathing(rng: np.random.Generator, rate_bpm: float, duration_s: float) -> _Breathing:
    """Breaths whose durations vary by ±2-5 % and amplitudes by ±10-30 % around 1, rescaled so that the mean
    rate over ``[0, duration_s]`` is exactly ``rate_bpm``."""
    period = 60.0 / rate_bpm
    count = int(duration_s / (0.7 * period)) + 2
    nominal = period * (1.0 + rng.uniform(0.02, 0.05) * rng.uniform(-1.0, 1.0, count))
    amplitudes = 1.0 + rng.uniform(0.1, 0.3) * rng.uniform(-1.0, 1.0, count)
    inhale, sharpness = rng.uniform(0.33, 0.45), int(rng.integers(1, 3))

    def schedule(scale: float) -> _Breathing:
        durations = nominal * scale
        return _Breathing(np.concatenate([[0.0], np.cumsum(durations)[:-1]]), durations, amplitudes, inhale, sharpness)

    def rate_error(scale: float) -> float:
        return float(schedule(scale).cycles(np.array([duration_s]))[0]) * 60.0 / duration_s - rate_bpm

    return schedule(brentq(rate_error, 0.8, 1.25, xtol=1e-13))
