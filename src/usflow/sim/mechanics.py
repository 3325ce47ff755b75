"""Probe compression mechanics: stress under the probe, strain-stiffening tissue, the vessel tube law and
the smooth compression map ``G`` (with its exact inverse).

Coordinates: ``xi`` lateral body position relative to the probe centre (mm), ``Y`` undeformed depth (mm);
``G`` maps them to the probe frame ``(x, y)`` (mm, ``y`` = depth below the probe face).

Model (plane of the image, mean probe pressure ``p̄ = F / (width · elevation)``; the mechanical values are
those of the location, :class:`~usflow.sim.location.Location`):

1. Vertical stress ``σ(xi, Y) = p̄ · I(xi, Y)`` of a loaded rectangle on an elastic half-space (Boussinesq,
   integrated by Holl / Newmark), evaluated in the imaging plane (elevation centre). A tilted probe loads its
   heel more than its toe: the pressure varies linearly across the face, superposed from strips.
2. Local compressive strain from the exponential (Fung) law of the tissue at that point,
   ``ε = ln(1 + β σ / E0) / β`` — strain-stiffening, so displacement grows sublinearly with force.
   Bone is rigid (ε = 0). ε is smoothed over ``strain_smoothing_mm`` (bonded layers, no slip).
3. Probe-frame displacement: the skin stays on the probe face and tissue moves toward it,
   ``u_y(xi, Y) = −∫_0^Y ε dY'``; the squeezed volume bulges sideways (near-incompressible),
   ``u_x(xi, Y) = ν_lat ∫_0^xi ε dxi'`` (the remaining share leaves the plane in elevation).
4. A tilted probe also pushes the skin sideways, with a tangential traction ``q = r · σ`` (``r = tan(tilt)``
   while the skin sticks, the friction coefficient once it slides). The shear strain follows the same
   stiffening law with the shear modulus ``E0 / 3`` (incompressible), ``γ = sign(q) ln(1 + β|q|/G0) / β``, and
   the deeper tissue lags behind the skin by ``∫_0^Y γ dY'`` (added to ``u_x``).

``G`` is stored as two monotone maps, ``G = H ∘ K``: ``K`` moves points vertically
(``y = Y + u_y(xi, Y)``) and ``H`` laterally (``x = xi + ũ_x(xi, y)``, ``ũ_x`` tabulated at the compressed
depth), both bilinear on a 0.5 mm node grid. Each is strictly monotone along its axis (``ε < 1``), so ``G``
never folds and is inverted exactly, one piecewise-linear 1-D solve per axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import gaussian_filter

from usflow.sim.anatomy import Anatomy
from usflow.sim.config import PhantomConfig, VesselMechanics
from usflow.sim.location import Location
from usflow.sim.tissue import TissueType

__all__ = [
    "probe_pressure_kpa",
    "boussinesq_influence",
    "fung_strain",
    "tube_law_area",
    "lumen_scales",
    "CompressionField",
    "compression_field",
]

_GRID_SPACING_MM = 0.5  # node spacing of the compression map
_GRID_LATERAL_MARGIN_MM = 12.0  # beyond the probe edges


_HEEL_TOE_STRIPS = 8  # strips of constant pressure that make up a linearly varying contact pressure


def probe_pressure_kpa(force_n: float, width_mm: float, elevation_mm: float) -> float:
    """Mean contact pressure (kPa) of force ``force_n`` (N) on a ``width_mm × elevation_mm`` face
    (22 N on 40 × 10 mm → 55 kPa)."""
    return 1e3 * force_n / (width_mm * elevation_mm)


def boussinesq_influence(xi_mm: np.ndarray, depth_mm: np.ndarray, width_mm: float, elevation_mm: float,
                         heel_toe: float = 0.0) -> np.ndarray:
    """``σ_zz / p̄`` below the probe face, in the imaging plane; ``xi_mm``, ``depth_mm`` any equal shapes, mm.

    The pressure is ``p̄ (1 + heel_toe · ξ / (w/2))`` across the face (uniform for ``heel_toe = 0``), made of
    strips of constant pressure. Each strip ``[a, b] × [−e/2, e/2]`` is a difference of Holl's closed forms for
    the corner of a loaded ``L × B`` rectangle on a half-space, ``(1/2π)[atan(LB / zR3) + LBz/R3 (1/R1² + 1/R2²)]``
    (signed lengths handle points outside the face). 1 under a uniform face at the surface.
    """
    z = np.maximum(np.asarray(depth_mm, dtype=np.float64), 1e-6)
    half_w, half_e = width_mm / 2, elevation_mm / 2

    def corner(length):
        r1 = np.sqrt(length**2 + z**2)
        r2 = np.sqrt(half_e**2 + z**2)
        r3 = np.sqrt(length**2 + half_e**2 + z**2)
        lb = length * half_e
        return (np.arctan(lb / (z * r3)) + lb * z / r3 * (1 / r1**2 + 1 / r2**2)) / (2 * np.pi)

    xi = np.asarray(xi_mm, dtype=np.float64)
    if heel_toe == 0.0:
        return 2.0 * (corner(half_w - xi) + corner(half_w + xi))
    edges = np.linspace(-half_w, half_w, _HEEL_TOE_STRIPS + 1)
    total = np.zeros(np.broadcast_shapes(xi.shape, z.shape))
    for a, b in zip(edges[:-1], edges[1:]):
        relative_pressure = 1.0 + heel_toe * (a + b) / (2.0 * half_w)
        total += relative_pressure * 2.0 * (corner(b - xi) - corner(a - xi))
    return total


def fung_strain(stress_kpa, modulus_kpa, stiffening):
    """Compressive strain of the exponential law ``σ = E0/β (exp(βε) − 1)``: ``ε = ln(1 + βσ/E0)/β``
    (arrays broadcast; ``E0 = inf`` is rigid)."""
    return np.log1p(stiffening * np.asarray(stress_kpa) / modulus_kpa) / stiffening


def _elastic_tables(location: Location) -> tuple[np.ndarray, np.ndarray]:
    """``E0`` (kPa) and ``β`` per :class:`TissueType`. Vessels, walls and fascia follow the host muscle (the
    vessels' own collapse is the tube law of :mod:`usflow.sim.deformation`); bone is rigid."""
    modulus = np.full(len(TissueType), location.muscle.modulus_kpa)
    stiffening = np.full(len(TissueType), location.muscle.stiffening)
    for tissue, elastic in ((TissueType.SKIN, location.skin), (TissueType.FAT, location.fat)):
        modulus[tissue], stiffening[tissue] = elastic.modulus_kpa, elastic.stiffening
    modulus[TissueType.BONE] = np.inf
    return modulus, stiffening


def tube_law_area(stress_kpa: float, mech: VesselMechanics) -> float:
    """Lumen area ratio ``A/A0 = (1 + max(σ − P, 0)/K)^(−2/3)`` (Shapiro's collapsible-tube law)."""
    return float((1.0 + max(stress_kpa - mech.pressure_kpa, 0.0) / mech.collapse_stiffness_kpa) ** (-2.0 / 3.0))


def lumen_scales(area_ratio: float, widening: float) -> tuple[float, float]:
    """Lateral and vertical axis scales ``(S_x, S_y)`` of a lumen with area ratio ``S_x S_y = area_ratio``
    and width growth ``S_x = 1 + widening (1 − S_y)``."""
    if widening == 0.0:
        return 1.0, area_ratio
    g = widening
    s_y = ((1 + g) - np.sqrt((1 + g) ** 2 - 4 * g * area_ratio)) / (2 * g)
    return 1.0 + g * (1.0 - s_y), float(s_y)


@dataclass(frozen=True)
class CompressionField:
    """The compression map ``G`` of one pose on the node grid (see module doc).

    xi0_mm: lateral coordinate of node column 0 (relative to the probe centre); spacing_mm: node spacing;
    uy: (ny, nx) vertical displacement at body nodes ``(xi_j, Y_i)`` (mm, negative = toward the probe);
    ux: (ny, nx) lateral displacement at ``(xi_j, y_i)`` with ``y`` the compressed depth (mm);
    strain: (ny, nx) smoothed compressive strain at the body nodes.
    """

    xi0_mm: float
    spacing_mm: float
    uy: np.ndarray
    ux: np.ndarray
    strain: np.ndarray

    def forward(self, xi_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body points ``(xi, Y)`` (1-D, mm) → probe-frame points ``(x, y)`` (mm)."""
        xi, y = _as_1d_pair(xi_mm, y_mm)
        out_x, out_y = np.empty_like(xi), np.empty_like(xi)
        _forward_kernel(xi, y, self.uy, self.ux, self.xi0_mm, self.spacing_mm, out_x, out_y)
        return out_x, out_y

    def inverse(self, x_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Probe-frame points ``(x, y)`` (1-D, mm) → body points ``(xi, Y)``; exact inverse of :meth:`forward`."""
        x, y = _as_1d_pair(x_mm, y_mm)
        out_xi, out_y = np.empty_like(x), np.empty_like(x)
        _inverse_kernel(x, y, self.uy, self.ux, self.xi0_mm, self.spacing_mm, out_xi, out_y)
        return out_xi, out_y

    def strain_at(self, xi_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
        """Smoothed compressive strain at body points ``(xi, Y)`` (1-D, mm), bilinear between the nodes."""
        xi, y = _as_1d_pair(xi_mm, y_mm)
        out = np.empty_like(xi)
        _bilinear_kernel(xi, y, self.strain, self.xi0_mm, self.spacing_mm, out)
        return out


def _as_1d_pair(a, b) -> tuple[np.ndarray, np.ndarray]:
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if a.ndim != 1 or a.shape != b.shape:
        raise ValueError(f"expected two 1-D coordinate arrays of equal length, got {a.shape} and {b.shape}")
    return a, b


@lru_cache(maxsize=8)
def _node_grid(config: PhantomConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lateral nodes (nx,) and depth nodes (ny,) of a config's compression grid (mm)."""
    h = _GRID_SPACING_MM
    half = np.ceil((config.field_of_view_mm / 2 + _GRID_LATERAL_MARGIN_MM) / h) * h
    xi = np.linspace(-half, half, int(round(2 * half / h)) + 1)
    depth = config.field_of_view_mm + config.depth_margin_mm
    y = np.arange(0.0, depth + h / 2, h)
    for arr in (xi, y):
        arr.setflags(write=False)
    return xi, y


@lru_cache(maxsize=16)
def _node_influence(config: PhantomConfig, width_mm: float, heel_toe: float) -> np.ndarray:
    """``σ_zz / p̄`` (ny, nx) on the node grid of a probe face: the same for every force of a location."""
    xi, y = _node_grid(config)
    influence = boussinesq_influence(xi[None, :], y[:, None], width_mm, config.probe_elevation_mm, heel_toe)
    influence.setflags(write=False)
    return influence


def compression_field(anatomy: Anatomy, config: PhantomConfig, location: Location, force_n: float,
                      probe_x_mm: float) -> CompressionField:
    """The compression map ``G`` for probe force ``force_n`` (N) at lateral probe position ``probe_x_mm``, in the
    probe frame of the location's tilted probe (node ``(xi, Y)`` sees body point ``(probe_x + xi − Y tan(tilt), Y)``)."""
    xi, y = _node_grid(config)
    h = _GRID_SPACING_MM
    influence = _node_influence(config, location.probe_width_mm, location.heel_toe)
    body_x = probe_x_mm + xi[None, :] - location.tilt_slope * y[:, None]
    labels = anatomy.labels(body_x, np.broadcast_to(y[:, None], influence.shape))
    modulus, stiffening = _elastic_tables(location)
    stress = probe_pressure_kpa(force_n, location.probe_width_mm, config.probe_elevation_mm) * influence
    strain = fung_strain(stress, modulus[labels], stiffening[labels])
    strain = gaussian_filter(strain, config.strain_smoothing_mm / h, mode="nearest")
    traction = location.tangential_ratio * stress  # kPa, signed
    shear = np.sign(traction) * fung_strain(np.abs(traction), modulus[labels] / 3.0, stiffening[labels])
    shear = gaussian_filter(shear, config.strain_smoothing_mm / h, mode="nearest")
    uy = -cumulative_trapezoid(strain, dx=h, axis=0, initial=0.0)
    lateral = cumulative_trapezoid(strain, dx=h, axis=1, initial=0.0)
    centre = (xi.size - 1) // 2
    ux_body = location.lateral_bulge * (lateral - lateral[:, centre : centre + 1])
    ux_body -= cumulative_trapezoid(shear, dx=h, axis=0, initial=0.0)
    ux = np.empty_like(ux_body)
    _tabulate_at_compressed_depth(uy, ux_body, h, ux)
    return CompressionField(float(xi[0]), h, uy, ux, strain)


@njit(cache=True, fastmath=True)
def _tabulate_at_compressed_depth(uy, ux_body, h, out):
    """``out[i, j] = ux_body(xi_j, Y*)`` where ``Y* + uy(xi_j, Y*) = i·h`` (monotone column inverse)."""
    ny, nx = uy.shape
    for j in range(nx):
        k = 0
        for i in range(ny):
            target = i * h
            while k < ny - 2 and (k + 1) * h + uy[k + 1, j] <= target:
                k += 1
            c0 = k * h + uy[k, j]
            c1 = (k + 1) * h + uy[k + 1, j]
            if target >= c1:
                out[i, j] = ux_body[ny - 1, j]
            else:
                t = (target - c0) / (c1 - c0)
                out[i, j] = (1.0 - t) * ux_body[k, j] + t * ux_body[k + 1, j]


@njit(cache=True, inline="always", fastmath=True)
def _cell(coord, n):
    """Index and fraction of ``coord`` (in node units) in a grid of ``n`` nodes, clamped."""
    f = min(max(coord, 0.0), n - 1.000000001)
    i = int(f)
    return i, f - i


@njit(cache=True, inline="always", fastmath=True)
def _blend(table, i, j, a, b):
    """Bilinear value of ``table`` in cell ``(i, j)`` at fractions ``(b, a)`` (rows, columns)."""
    return (1 - a) * ((1 - b) * table[i, j] + b * table[i + 1, j]) + a * ((1 - b) * table[i, j + 1] + b * table[i + 1, j + 1])


@njit(cache=True, inline="always", fastmath=True)
def compress_point(xi, y, uy, ux, xi0, h):
    """``G`` at one body point ``(xi, Y)`` (mm) → ``(x, y)`` (mm); ``uy``, ``ux`` and grid as in
    :class:`CompressionField`."""
    ny, nx = uy.shape
    j, a = _cell((xi - xi0) / h, nx)
    i, b = _cell(y / h, ny)
    yy = y + _blend(uy, i, j, a, b)
    i, b = _cell(yy / h, ny)
    return xi + _blend(ux, i, j, a, b), yy


@njit(cache=True, inline="always", fastmath=True)
def compress_point_with_strain(xi, y, uy, ux, strain, xi0, h):
    """:func:`compress_point` and the strain at the body point, ``(x, y, ε)``, sharing the body point's cell."""
    ny, nx = uy.shape
    j, a = _cell((xi - xi0) / h, nx)
    i, b = _cell(y / h, ny)
    yy = y + _blend(uy, i, j, a, b)
    epsilon = _blend(strain, i, j, a, b)
    i, b = _cell(yy / h, ny)
    return xi + _blend(ux, i, j, a, b), yy, epsilon


@njit(cache=True, inline="always", fastmath=True)
def _compress_inverse_point(x, y, uy, ux, xi0, h, col, row):
    """``G⁻¹`` at one probe-frame point → ``(xi, Y, col, row)``.

    ``col``, ``row`` are the grid cells of the previous solution (search hints; any valid index works):
    points in raster order are found in O(1) steps, any point in at most one sweep of the grid.
    """
    ny, nx = uy.shape
    # H^-1: along the row at compressed depth y, r(j) = xi_j + ux(j) is increasing in j
    i, b = _cell(y / h, ny)
    j = min(max(col, 0), nx - 2)
    r0 = xi0 + j * h + (1 - b) * ux[i, j] + b * ux[i + 1, j]
    r1 = xi0 + (j + 1) * h + (1 - b) * ux[i, j + 1] + b * ux[i + 1, j + 1]
    while j > 0 and r0 > x:
        j -= 1
        r0, r1 = xi0 + j * h + (1 - b) * ux[i, j] + b * ux[i + 1, j], r0
    while j < nx - 2 and r1 <= x:
        j += 1
        r0, r1 = r1, xi0 + (j + 1) * h + (1 - b) * ux[i, j + 1] + b * ux[i + 1, j + 1]
    if x < r0:  # left of the grid: constant displacement
        xi = x - (r0 - xi0 - j * h)
    elif x > r1:  # right of the grid
        xi = x - (r1 - xi0 - (j + 1) * h)
    else:
        xi = xi0 + j * h + h * (x - r0) / (r1 - r0)
    # K^-1: along the blended column at xi, c(k) = Y_k + uy(k) is increasing in k
    jc, a = _cell((xi - xi0) / h, nx)
    k = min(max(row, 0), ny - 2)
    c0 = k * h + (1 - a) * uy[k, jc] + a * uy[k, jc + 1]
    c1 = (k + 1) * h + (1 - a) * uy[k + 1, jc] + a * uy[k + 1, jc + 1]
    while k > 0 and c0 > y:
        k -= 1
        c0, c1 = k * h + (1 - a) * uy[k, jc] + a * uy[k, jc + 1], c0
    while k < ny - 2 and c1 <= y:
        k += 1
        c0, c1 = c1, (k + 1) * h + (1 - a) * uy[k + 1, jc] + a * uy[k + 1, jc + 1]
    if y < c0:  # above the skin (uy = 0 there)
        yy = y - (c0 - k * h)
    elif y > c1:  # below the grid: constant displacement
        yy = y - (c1 - (k + 1) * h)
    else:
        yy = k * h + h * (y - c0) / (c1 - c0)
    return xi, yy, j, k


@njit(cache=True, inline="always", fastmath=True)
def bilinear_point(xi, y, table, xi0, h):
    """``table`` (ny, nx) on the node grid, bilinear at one body point ``(xi, Y)`` (mm), clamped to the grid."""
    ny, nx = table.shape
    j, a = _cell((xi - xi0) / h, nx)
    i, b = _cell(y / h, ny)
    return _blend(table, i, j, a, b)


@njit(cache=True, fastmath=True)
def _bilinear_kernel(xi, y, table, xi0, h, out):
    for n in range(xi.size):
        out[n] = bilinear_point(xi[n], y[n], table, xi0, h)


@njit(cache=True, fastmath=True)
def _forward_kernel(xi, y, uy, ux, xi0, h, out_x, out_y):
    for n in range(xi.size):
        out_x[n], out_y[n] = compress_point(xi[n], y[n], uy, ux, xi0, h)


@njit(cache=True, fastmath=True)
def _inverse_kernel(x, y, uy, ux, xi0, h, out_xi, out_y):
    col, row = 0, 0
    for n in range(x.size):
        out_xi[n], out_y[n], col, row = _compress_inverse_point(x[n], y[n], uy, ux, xi0, h, col, row)
