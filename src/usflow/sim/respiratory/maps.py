"""Numba point maps of the respiratory scene, body coordinates ``(X, Y)`` (mm) to the probe frame: the interface
``Y_p(X)`` (pleura or diaphragm), the depth share ``h(Y)``, the chest-wall map ``φ``, the sliding ``Σ`` below the
interface, the forward map of body points and the fixed-point inverse ``φ⁻¹``.

The maps are rational and polynomial (no exp / sin per point): every frame moves ~10⁵ scatterers and inverts
the map at every pixel.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def interface_depth(x, interface):
    """``Y_p(x) = d + s·x + ((x − c)² − c²) / 2R`` (mm) for ``interface = [d, s, 1/R, c]``; scalar or array."""
    return interface[0] + interface[1] * x + ((x - interface[3]) ** 2 - interface[3] ** 2) * (0.5 * interface[2])


@njit(cache=True, inline="always")
def depth_share(y, depth_scale):
    """``h(Y) = q / (1 + q)``, ``q = (Y / L)²``: 0 at the skin (held by the probe), ½ at ``L``, → 1 deeper."""
    q = (y / depth_scale) ** 2
    return q / (1.0 + q)


@njit(cache=True, inline="always")
def wall_point(x, y, level, field):
    """Probe-frame position (mm) of chest-wall body point ``(x, y)`` at breathing level ``level``:
    ``(x, y) + level · h(y) · (a_x m_x(x), a_y m_y(x))``, ``m(x) = 1 + Σ c_j T_j(x / W)`` (Chebyshev T1-T3)."""
    h = level * depth_share(y, field[2])
    t1 = x / field[3]
    t2 = 2.0 * t1 * t1 - 1.0
    t3 = t1 * (2.0 * t2 - 1.0)  # 4ξ³ − 3ξ
    mx = 1.0 + field[4] * t1 + field[5] * t2 + field[6] * t3
    my = 1.0 + field[7] * t1 + field[8] * t2 + field[9] * t3
    return x + h * field[0] * mx, y + h * field[1] * my


@njit(cache=True, inline="always")
def slide_point(x, y, slide, interface):
    """``Σ_slide(x, y)``: a point below the interface slid ``slide`` mm along it."""
    return x + slide, y + interface_depth(x + slide, interface) - interface_depth(x, interface)


@njit(cache=True)
def map_points(x, y, deep, level, slide, field, interface, out_x, out_y):
    """Forward map of body points ``(x, y)`` (N,) float64: ``φ(Σ_slide(p))`` where ``deep`` (N,) bool, else
    ``φ(p)``, at breathing level ``level``; results in ``out_x``, ``out_y`` (N,)."""
    for n in range(x.size):
        px, py = x[n], y[n]
        if deep[n]:
            px, py = slide_point(px, py, slide, interface)
        out_x[n], out_y[n] = wall_point(px, py, level, field)


@njit(cache=True, fastmath=True)
def invert_wall_map(x, y, level, field, tolerance, max_iterations, out_x, out_y):
    """``φ⁻¹`` of probe-frame points ``(x, y)`` (N,) by the fixed-point iteration ``p ← x − b·u(p)`` (a
    contraction: ``b |∇u| < 0.3``), stopped when the step is below ``tolerance`` mm; results in ``out_x``,
    ``out_y`` (N,)."""
    for n in range(x.size):
        px, py = x[n], y[n]
        for _ in range(max_iterations):
            fx, fy = wall_point(px, py, level, field)
            dx, dy = x[n] - fx, y[n] - fy
            px += dx
            py += dy
            if abs(dx) + abs(dy) < tolerance:
                break
        out_x[n], out_y[n] = px, py
