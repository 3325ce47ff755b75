"""Vessel collapse maps: a smooth, non-folding local deformation around each lumen, and its inverse.

One map per vessel, in normalised coordinates ``ξ = (X − cx)/a``, ``η = (Y − cy)/b``, ``t = ξ² + η²``:

    X' = X + A (X − cx) w(t),    Y' = Y + B (Y − cy) w(t),
    w(t) = 1 (t ≤ 1),   w(t) = (1/t − τ) / (1 − τ) (1 < t < t_c),   w = 0 (t ≥ t_c),   τ = 1/t_c.

Inside the lumen the map is affine (the ellipse stays an ellipse with semi-axes ``a(1+A)``, ``b(1+B)``);
outside, the displacement decays like the 1/r field of a deflating cavity in an incompressible medium and
vanishes at ``t_c`` (radius ``support`` in lumen radii). Its Jacobian determinant is

    det = (1 + Aw)(1 + Bw) + 2 t w'(t) [A cos²θ (1 + Bw) + B sin²θ (1 + Aw)],

linear in ``cos²θ``, so its minimum lies on an axis, where it factorises into
``(1 + Bw)(1 + A(w + 2tw'))`` and ``(1 + Aw)(1 + B(w + 2tw'))`` with ``w + 2tw' ≥ −(1+τ)/(1−τ)``.
Hence the map never folds if ``−1 < A, B < (1−τ)/(1+τ)`` (0.72 for a support of 2.5 radii);
:func:`valid_factor_range` gives that range and callers clip to it. Identity outside the support, so each
map is a bijection of the plane; vessels are composed one after the other.

``params``: float64 ``(n, 7)`` rows ``(cx, cy, a, b, A, B, t_c)`` in mm, applied in row order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["valid_factor_range", "collapse_forward", "collapse_inverse"]


def valid_factor_range(support: float) -> tuple[float, float]:
    """Open interval of ``A``, ``B`` for which a map with the given support (lumen radii) cannot fold."""
    tau = 1.0 / support**2
    return -1.0, (1.0 - tau) / (1.0 + tau)


def collapse_forward(x_mm: np.ndarray, y_mm: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply the vessel maps in row order to points ``(x, y)`` (1-D, mm); returns new arrays."""
    x = np.array(x_mm, dtype=np.float64)
    y = np.array(y_mm, dtype=np.float64)
    _forward_kernel(x, y, params)
    return x, y


def collapse_inverse(x_mm: np.ndarray, y_mm: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undo :func:`collapse_forward` (maps inverted in reverse row order); returns new arrays."""
    x = np.array(x_mm, dtype=np.float64)
    y = np.array(y_mm, dtype=np.float64)
    _inverse_kernel(x, y, params)
    return x, y


_NEWTON_STEPS = 6


@njit(cache=True)
def collapse_constants(params):
    """Per-vessel constants ``(cx, cy, 1/a, 1/b, tc, tau, A/(1-tau), B/(1-tau), 1/(1+A)², 1/(1+B)²)``."""
    out = np.empty((params.shape[0], 10))
    for k in range(params.shape[0]):
        cx, cy, a, b, A, B, tc = params[k, 0], params[k, 1], params[k, 2], params[k, 3], params[k, 4], params[k, 5], params[k, 6]
        tau = 1.0 / tc
        out[k] = (cx, cy, 1.0 / a, 1.0 / b, tc, tau, A / (1.0 - tau), B / (1.0 - tau), 1.0 / (1.0 + A) ** 2, 1.0 / (1.0 + B) ** 2)
    return out


@njit(cache=True, inline="always", fastmath=True)
def collapse_point(px, py, const):
    """All vessel maps, in row order, at one point (mm); ``const`` from :func:`collapse_constants`."""
    for k in range(const.shape[0]):
        dx = px - const[k, 0]
        dy = py - const[k, 1]
        t = (dx * const[k, 2]) ** 2 + (dy * const[k, 3]) ** 2
        if t < const[k, 4]:
            v = 1.0 - const[k, 5] if t <= 1.0 else 1.0 / t - const[k, 5]  # w (1 - tau)
            px += const[k, 6] * v * dx
            py += const[k, 7] * v * dy
    return px, py


@njit(cache=True, inline="always", fastmath=True)
def _quartic(s, xi2, eta2, ca, cb, tau):
    """``P(s)`` and ``P'(s)`` of the inverse (see :func:`_inverse_kernel`)."""
    qa = 1.0 + ca * (s - tau)
    qb = 1.0 + cb * (s - tau)
    qa2 = qa * qa
    qb2 = qb * qb
    m = xi2 * qb2 + eta2 * qa2
    p = qa2 * qb2 - s * m
    dp = 2.0 * qa * qb * (ca * qb + qa * cb) - m - 2.0 * s * (xi2 * qb * cb + eta2 * qa * ca)
    return p, dp


@njit(cache=True, fastmath=True)
def _forward_kernel(x, y, params):
    const = collapse_constants(params)
    for n in range(x.size):
        x[n], y[n] = collapse_point(x[n], y[n], const)


@njit(cache=True, fastmath=True)
def _solve_quartic(xi2, eta2, ca, cb, tau, tc, s):
    """Root ``s`` in (tau, 1) of :func:`_quartic` for each ``(xi2, eta2)``: fixed Newton steps (branch-free,
    vectorised) from ``1/clamp(xi2 + eta2, 1, tc)``; bisection where the residual is not yet 1e-12."""
    for j in range(xi2.size):
        sj = 1.0 / min(max(xi2[j] + eta2[j], 1.0), tc)
        for _ in range(_NEWTON_STEPS):
            p, dp = _quartic(sj, xi2[j], eta2[j], ca, cb, tau)
            sj = min(max(sj - p / dp, tau), 1.0) if dp < 0.0 else sj
        s[j] = sj
    for j in range(xi2.size):
        p, dp = _quartic(s[j], xi2[j], eta2[j], ca, cb, tau)
        if abs(p) > 1e-12:
            lo, hi = tau, 1.0
            for _ in range(60):
                s[j] = 0.5 * (lo + hi)
                if _quartic(s[j], xi2[j], eta2[j], ca, cb, tau)[0] > 0.0:
                    lo = s[j]
                else:
                    hi = s[j]


@njit(cache=True, fastmath=True)
def _inverse_kernel(x, y, params):
    """Vessel maps inverted in reverse order. Preimages outside a lumen solve ``t - xi²/(1+Aw)² -
    eta²/(1+Bw)² = 0`` for t in (1, tc); with ``s = 1/t``, ``w = (s - tau)/(1 - tau)`` is linear in s and the
    equation becomes the quartic ``P(s) = qa² qb² - s (xi² qb² + eta² qa²) = 0`` (``qa = 1 + Aw``,
    ``qb = 1 + Bw``), with P > 0 at s = tau, P < 0 at s = 1 and one root (the map is a bijection)."""
    const = collapse_constants(params)
    n = x.size
    index = np.empty(n, dtype=np.int64)
    xi2 = np.empty(n)
    eta2 = np.empty(n)
    s = np.empty(n)
    for k in range(const.shape[0] - 1, -1, -1):
        cx, cy, tc, tau, ca, cb = const[k, 0], const[k, 1], const[k, 4], const[k, 5], const[k, 6], const[k, 7]
        m = 0
        for i in range(n):
            u = ((x[i] - cx) * const[k, 2]) ** 2
            v = ((y[i] - cy) * const[k, 3]) ** 2
            if u + v >= tc:
                continue
            if u * const[k, 8] + v * const[k, 9] <= 1.0:  # inside the deformed lumen: the map is affine
                x[i] = cx + (x[i] - cx) / (1.0 + ca * (1.0 - tau))
                y[i] = cy + (y[i] - cy) / (1.0 + cb * (1.0 - tau))
                continue
            index[m], xi2[m], eta2[m] = i, u, v
            m += 1
        _solve_quartic(xi2[:m], eta2[:m], ca, cb, tau, tc, s[:m])
        for j in range(m):
            i = index[j]
            x[i] = cx + (x[i] - cx) / (1.0 + ca * (s[j] - tau))
            y[i] = cy + (y[i] - cy) / (1.0 + cb * (s[j] - tau))
