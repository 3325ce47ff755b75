"""Simulated 6-axis force/torque sensor: bias, white noise and contact noise, with zeroing.

A reading is ``true + bias + white + contact − offset`` where

* ``bias`` ``(6,)`` is a constant offset (mounting preload, drift), removed by :meth:`zero`;
* ``white`` is Gaussian with per-axis std ``white_std`` ``(6,)`` (electronics);
* ``contact`` is a first-order Gauss–Markov process (correlation time ``contact_correlation_s``)
  whose stationary std is ``contact_std_per_n`` times the normal force — stick–slip of the gel
  film and tissue inhomogeneity under a moving probe, zero out of contact;
* ``offset`` is the reading stored by the last :meth:`zero` (as UR's ``zeroFtSensor``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FTSensor"]


def _six(x, name: str) -> np.ndarray:
    x = np.broadcast_to(np.asarray(x, dtype=float), (6,)).copy()
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be a finite scalar or 6 values")
    return x


class FTSensor:
    """Noisy biased F/T sensor (see module docstring).

    Args:
        bias: ``(6,)`` N and N·m.
        white_std: ``(6,)`` or scalar, N and N·m.
        contact_std_per_n: ``(6,)`` or scalar, stationary contact-noise std per newton of normal force.
        contact_correlation_s: correlation time of the contact noise, seconds.
        seed: random seed.
    """

    def __init__(self, *, bias=(0.6, -0.9, 0.4, 0.01, -0.02, 0.01), white_std=(0.15, 0.15, 0.15, 0.002, 0.002, 0.002),
                 contact_std_per_n=(0.03, 0.02, 0.03, 0.001, 0.0005, 0.001), contact_correlation_s: float = 0.03,
                 seed: int = 0):
        self.bias = _six(bias, "bias")
        self.white_std = _six(white_std, "white_std")
        self.contact_std_per_n = _six(contact_std_per_n, "contact_std_per_n")
        if np.any(self.white_std < 0) or np.any(self.contact_std_per_n < 0) or contact_correlation_s <= 0:
            raise ValueError("noise stds must be >= 0 and contact_correlation_s > 0")
        self.correlation_s = float(contact_correlation_s)
        self._rng = np.random.default_rng(seed)
        self._contact = np.zeros(6)
        self.offset = np.zeros(6)
        self.last_raw = self.bias.copy()

    def measure(self, true_wrench: np.ndarray, normal_force_n: float, dt: float) -> np.ndarray:
        """One reading ``(6,)`` of ``true_wrench`` ``(6,)``, advancing the contact noise by ``dt`` s."""
        a = np.exp(-dt / self.correlation_s)
        unit = self._rng.standard_normal(12)
        self._contact = a * self._contact + np.sqrt(1.0 - a * a) * unit[6:]
        noise = self.white_std * unit[:6] + self.contact_std_per_n * normal_force_n * self._contact
        self.last_raw = true_wrench + self.bias + noise
        return self.last_raw - self.offset

    def zero(self) -> None:
        """Subtract the latest raw reading from all later ones (call out of contact)."""
        self.offset = self.last_raw.copy()
