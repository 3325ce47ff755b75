"""Kalman-like fusion of the SLERP and force-feedback angular velocities (thesis Eqs 3.8–3.9).

The SLERP rate is the (trivial) process model, the force-feedback rate the measurement:

    ω̃ = ω_FF − ω_slerp                     (3.8)
    ω = ω_slerp + K ω̃,   K = (I₃ + R)⁻¹      (3.9)

with ``R`` the covariance of the force sensor's observation noise. :class:`FixedGain` keeps
``K = k I₃`` (thesis: 0.5); :class:`NoiseAdaptiveGain` estimates ``R`` online.
``R → 0`` gives ``K → I`` (trust the force), ``R → ∞`` gives ``K → 0`` (trust SLERP).
"""

from __future__ import annotations

import numpy as np

from usflow.robot.force_feedback import PAIRING

__all__ = ["fuse", "gain_from_covariance", "FixedGain", "NoiseAdaptiveGain"]


def fuse(omega_slerp: np.ndarray, omega_ff: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Eqs 3.8–3.9: fused angular velocity ``(3,)`` from ``omega_slerp``, ``omega_ff`` ``(3,)`` and ``gain`` ``(3, 3)``."""
    omega_slerp = np.asarray(omega_slerp, dtype=float)
    return omega_slerp + np.asarray(gain) @ (np.asarray(omega_ff, dtype=float) - omega_slerp)


def gain_from_covariance(covariance: np.ndarray) -> np.ndarray:
    """``K = (I₃ + R)⁻¹`` for a ``(3, 3)`` positive semi-definite ``R``."""
    covariance = np.asarray(covariance, dtype=float)
    if covariance.shape != (3, 3) or np.any(np.linalg.eigvalsh((covariance + covariance.T) / 2) < -1e-12):
        raise ValueError(f"covariance must be a (3, 3) positive semi-definite matrix, got shape {covariance.shape}")
    return np.linalg.inv(np.eye(3) + covariance)


class FixedGain:
    """``K = k I₃`` with ``0 ≤ k ≤ 1`` (thesis: 0.5)."""

    def __init__(self, *, k: float = 0.5):
        if not 0.0 <= k <= 1.0:
            raise ValueError(f"k must be in [0, 1], got {k}")
        self.k = float(k)

    def reset(self) -> None:
        """Nothing to forget."""

    def update(self, force: np.ndarray, dt: float) -> np.ndarray:
        """The gain ``(3, 3)``; ``force`` and ``dt`` are ignored."""
        return self.k * np.eye(3)


class NoiseAdaptiveGain:
    """``K = (I₃ + R)⁻¹`` from an online estimate of the force-noise covariance.

    The noise is what the force does around its own slow trend: ``f̄`` is an exponential moving
    average of the force with time constant ``trend_s`` (slower than the sensor and contact noise,
    faster than the scan), and ``Σ`` an exponential moving average of ``(f − f̄)(f − f̄)ᵀ`` (N²)
    over ``window_s``. ``R = P Σ Pᵀ`` puts it on the angular axes each force drives
    (:data:`~usflow.robot.force_feedback.PAIRING`), in N² as in the thesis (the SLERP process
    variance is the unit of the identity).

    Args:
        trend_s: time constant of the force trend, seconds.
        window_s: averaging time constant of the covariance, seconds.
        initial_variance_n2: ``Σ`` before any data (1 N² gives the thesis' K = 0.5 at start).
    """

    def __init__(self, *, trend_s: float = 0.2, window_s: float = 0.5, initial_variance_n2: float = 1.0):
        if trend_s <= 0 or window_s <= 0 or initial_variance_n2 < 0:
            raise ValueError("trend_s and window_s must be > 0 and initial_variance_n2 >= 0")
        self.trend_s = float(trend_s)
        self.window_s = float(window_s)
        self.initial_variance = float(initial_variance_n2)
        self.reset()

    def reset(self) -> None:
        """Forget the data seen so far."""
        self.covariance = self.initial_variance * np.eye(3)
        self._trend: np.ndarray | None = None

    def update(self, force: np.ndarray, dt: float) -> np.ndarray:
        """Add the force sample ``(3,)`` N taken ``dt`` s after the previous one; return ``K`` ``(3, 3)``."""
        force = np.asarray(force, dtype=float)
        if self._trend is None:
            self._trend = force.copy()
        else:
            self._trend += min(1.0, dt / self.trend_s) * (force - self._trend)
            residual = force - self._trend
            self.covariance += min(1.0, dt / self.window_s) * (np.outer(residual, residual) - self.covariance)
        return gain_from_covariance(PAIRING @ self.covariance @ PAIRING.T)
