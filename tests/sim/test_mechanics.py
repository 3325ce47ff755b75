"""Forward map φ: strain stiffening, stress under the probe, tube law, no folding, exact inversion."""

import numpy as np
import pytest

from usflow.sim import PhantomConfig, PhantomScene
from usflow.sim.collapse import collapse_forward, collapse_inverse, valid_factor_range
from usflow.sim.config import Elastic
from usflow.sim.mechanics import boussinesq_influence, fung_strain, probe_pressure_kpa, tube_law_area

CONFIG = PhantomConfig()


@pytest.fixture(scope="module")
def scenes():
    return [PhantomScene(seed) for seed in (0, 1, 6)]


def _det_on_grid(fx, fy, step):
    dxdX, dxdY = np.gradient(fx, step, axis=1), np.gradient(fx, step, axis=0)
    dydX, dydY = np.gradient(fy, step, axis=1), np.gradient(fy, step, axis=0)
    return dxdX * dydY - dxdY * dydX


def test_probe_pressure_matches_notes():
    assert probe_pressure_kpa(22.0, 40.0, 10.0) == pytest.approx(55.0)


def test_stress_is_largest_under_the_probe_and_decays_with_depth():
    depth = np.array([0.5, 5.0, 10.0, 20.0, 40.0])
    centre = boussinesq_influence(np.zeros_like(depth), depth, 40.0, 10.0)
    assert centre[0] == pytest.approx(1.0, abs=1e-3)
    assert np.all(np.diff(centre) < 0)
    assert boussinesq_influence(20.0, 0.5, 40.0, 10.0) == pytest.approx(0.5, abs=0.01)  # probe edge
    assert boussinesq_influence(30.0, 5.0, 40.0, 10.0) < 0.05  # beside the probe
    assert boussinesq_influence(-7.0, 12.0, 40.0, 10.0) == pytest.approx(boussinesq_influence(7.0, 12.0, 40.0, 10.0))


def test_a_tilted_probe_loads_its_heel_more():
    """Heel-toe pressure ``p̄ (1 + g ξ / (w/2))``: the same total load, more of it under the +ξ edge."""
    xi = np.linspace(-18.0, 18.0, 7)
    uniform = boussinesq_influence(xi, 1.0, 40.0, 10.0)
    tilted = boussinesq_influence(xi, 1.0, 40.0, 10.0, heel_toe=0.4)
    assert tilted[-1] > 1.25 * uniform[-1] and tilted[0] < 0.75 * uniform[0]
    assert tilted[3] == pytest.approx(uniform[3], abs=0.03)  # the mean pressure acts at the centre
    wide = np.linspace(-200.0, 200.0, 4001)
    load = [np.trapezoid(boussinesq_influence(wide, 15.0, 40.0, 10.0, heel_toe=g), wide) for g in (0.0, 0.4)]
    assert load[1] == pytest.approx(load[0], rel=1e-3)  # equilibrium: the load at depth is the same


def test_tissue_strain_stiffens():
    law = Elastic(modulus_kpa=40.0, stiffening=6.0)
    stress = np.array([10.0, 20.0, 40.0])
    strain = fung_strain(stress, law.modulus_kpa, law.stiffening)
    assert strain[1] < 2 * strain[0] and strain[2] < 2 * strain[1]
    # tangent modulus E0 exp(βε) grows exp(0.25 β) ≈ 4.5-fold between 5 % and 30 % strain
    tangent = law.modulus_kpa * np.exp(law.stiffening * np.array([0.05, 0.30]))
    assert tangent[1] / tangent[0] == pytest.approx(np.exp(1.5))
    sigma = law.modulus_kpa / law.stiffening * np.expm1(law.stiffening * 0.3)
    assert fung_strain(sigma, law.modulus_kpa, law.stiffening) == pytest.approx(0.3)


def test_tube_law_collapses_veins_not_arteries(scenes):
    for scene in scenes:
        vein, artery = scene.location.vein, scene.location.artery
        assert tube_law_area(0.5, vein) == 1.0  # below venous pressure: open
        assert tube_law_area(20.0, vein) < 0.25
        assert tube_law_area(25.0, artery) > 0.8  # ~ the stress at an artery 12 mm deep at 22 N


def test_compression_is_strongest_near_the_probe(scenes):
    strain = scenes[0].deformation(22.0).compression.strain  # (depth, lateral) on the node grid
    centre = strain.shape[1] // 2
    assert strain[:20, centre].mean() > strain[60:80, centre].mean() > strain[100:, centre].mean()
    assert strain[20, centre] > 3 * strain[20, 5]  # 10 mm deep: under the probe vs 10 mm beside it


@pytest.mark.parametrize("force", [2.0, 12.0, 22.0, 30.0])
def test_forward_map_never_folds(scenes, force):
    step = 0.05
    gx, gy = np.meshgrid(np.arange(-24.0, 24.0, step), np.arange(0.0, 48.0, step))
    for scene in scenes:
        fx, fy = scene.deformation(force).forward(gx.ravel(), gy.ravel())
        det = _det_on_grid(fx.reshape(gx.shape), fy.reshape(gx.shape), step)
        assert det.min() > 0.05


def test_inversion_error_is_negligible(scenes):
    centres = (np.arange(CONFIG.image_size) + 0.5) * CONFIG.pixel_spacing_mm
    px, py = (a.ravel() for a in np.meshgrid(centres - CONFIG.field_of_view_mm / 2, centres))
    rng = np.random.default_rng(0)
    for scene in scenes:
        for force, probe_x in ((22.0, 0.0), (30.0, 0.0), (8.0, -13.7)):
            phi = scene.deformation(force, probe_x)
            bx, by = phi.inverse(px, py)
            fx, fy = phi.forward(bx, by)
            err_px = np.hypot(fx - px, fy - py).max() / CONFIG.pixel_spacing_mm
            assert err_px < 1e-6
            # and the other way round, at random body points around the vessels
            x0 = rng.uniform(-20, 20, 5000) + probe_x
            y0 = rng.uniform(0, 45, 5000)
            bx, by = phi.inverse(*phi.forward(x0, y0))
            assert np.hypot(bx - x0, by - y0).max() < 1e-6


def test_collapse_map_folding_bound_is_tight():
    support = 2.5
    lo, hi = valid_factor_range(support)
    step = 0.01
    gx, gy = np.meshgrid(np.arange(-3, 3, step), np.arange(-3, 3, step))

    def min_det(a_factor, b_factor):
        params = np.array([[0.0, 0.0, 1.0, 1.0, a_factor, b_factor, support**2]])
        fx, fy = collapse_forward(gx.ravel(), gy.ravel(), params)
        return _det_on_grid(fx.reshape(gx.shape), fy.reshape(gx.shape), step).min()

    for a_factor, b_factor in ((hi - 0.02, lo + 0.02), (lo + 0.02, hi - 0.02), (0.2, -0.95)):
        assert min_det(a_factor, b_factor) > 0
    assert min_det(0.0, hi + 0.15) < 0  # beyond the bound the map folds: the bound is not loose


def test_collapse_inverse_inside_and_outside_the_lumen():
    params = np.array([[3.0, 20.0, 5.0, 4.5, 0.15, -0.8, 6.25], [14.0, 18.0, 4.0, 4.0, -0.05, 0.2, 6.25]])
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-15, 30, 20000), rng.uniform(0, 40, 20000)
    bx, by = collapse_inverse(*collapse_forward(x, y, params), params)
    assert np.hypot(bx - x, by - y).max() < 1e-9


def test_lumen_areas_follow_the_tube_law(scenes):
    """Each vessel map is set so that the total lumen deformation (own map, neighbours' maps and the tissue
    compression together) has the tube-law area: compare with the lumen seen on the pixel grid."""
    centres = (np.arange(CONFIG.image_size) + 0.5) * CONFIG.pixel_spacing_mm
    px, py = (a.ravel() for a in np.meshgrid(centres - CONFIG.field_of_view_mm / 2, centres))
    n = CONFIG.image_size
    checked = 0
    for scene in scenes:
        poses = [scene.deformation(force) for force in (2.0, 22.0)]
        body = [phi.inverse(px, py) for phi in poses]
        for k, v in enumerate(scene.anatomy.vessels):
            lumens = [((((bx - v.x_mm) / v.a_mm) ** 2 + ((by - v.y_mm) / v.b_mm) ** 2) <= 1).reshape(n, n) for bx, by in body]
            if any(lumen[[0, -1]].any() or lumen[:, [0, -1]].any() or not lumen.any() for lumen in lumens):
                continue  # (partly) outside the image at some force
            areas = [lumen.sum() for lumen in lumens]
            predicted = poses[1].lumen_area_ratio[k] / poses[0].lumen_area_ratio[k]
            assert areas[1] / areas[0] == pytest.approx(predicted, rel=0.05)
            checked += 1
    assert checked >= 3  # vessels fully in view in these three locations
