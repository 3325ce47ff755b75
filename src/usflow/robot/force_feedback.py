"""Force-feedback law (thesis Eqs 3.5–3.7), in the probe frame.

Eq 3.5: ``v_y = −D_y (f_y − f_y,d)`` keeps the contact force along the probe at ``f_y,d = −8 N``
(the force the probe exerts on the body, y pointing back along the probe: pressing harder makes
``f_y`` more negative, and ``v_y > 0`` retracts).

Eqs 3.6–3.7 level the probe on the surface by rotating until the lateral forces vanish
(``f_x,d = f_z,d = 0``). A tilt about probe z leans the face along x and shows up as ``f_x``; a tilt
about probe x shows up as ``f_z``. So the rotation that nulls ``f_x`` is about z and the one that
nulls ``f_z`` is about x — the thesis prints ``ω_x`` next to ``f_x``, which in a right-handed frame
with y along the probe cannot level it. We implement the rotation that does:

    ω_FF,x = −D_x (f_z − f_z,d),    ω_FF,z = +D_z (f_x − f_x,d),    ω_FF,y = 0,

i.e. ``ω_FF = −D ⊙ (e_y × (f − f_d))`` (:data:`PAIRING`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ForceFeedback", "PAIRING"]

PAIRING = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
"""``(3, 3)``: ``PAIRING @ e == e_y × e`` maps a force error to the axis that nulls it."""


class ForceFeedback:
    """Eqs 3.5–3.7.

    Args:
        gains: ``(D_x, D_y, D_z)``; ``D_y`` in m/s per N, ``D_x``, ``D_z`` in rad/s per N, all > 0.
        desired_force_n: ``(f_x,d, f_y,d, f_z,d)`` newtons, thesis ``(0, −8, 0)``.
    """

    def __init__(self, *, gains=(0.6, 0.004, 0.6), desired_force_n=(0.0, -8.0, 0.0)):
        self.gains = np.asarray(gains, dtype=float)
        self.desired = np.asarray(desired_force_n, dtype=float)
        if self.gains.shape != (3,) or np.any(self.gains <= 0):
            raise ValueError(f"gains must be 3 positive numbers (D_x, D_y, D_z), got {gains}")
        if self.desired.shape != (3,):
            raise ValueError(f"desired_force_n must have 3 entries in newtons, got {desired_force_n}")

    def linear_velocity_y(self, force: np.ndarray) -> float:
        """Eq 3.5: ``v_y`` (m/s) from the measured force ``(3,)`` N in the probe frame."""
        return float(-self.gains[1] * (force[1] - self.desired[1]))

    def angular_velocity(self, force: np.ndarray) -> np.ndarray:
        """Eqs 3.6–3.7: ``ω_FF`` ``(3,)`` rad/s in the probe frame from the measured force ``(3,)`` N."""
        return -self.gains * (PAIRING @ (np.asarray(force, dtype=float) - self.desired))
