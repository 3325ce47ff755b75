"""Locations differ: every randomised parameter varies across seeds within its range; the ground truth stays
exact for tilted probes and off-centre poses; speckle decorrelates out of plane as the beam profile predicts."""

import dataclasses

import numpy as np
import pytest

from usflow.eval.metrics import zncc
from usflow.flow import jacobian_determinant, warp
from usflow.sim import PhantomConfig, PhantomScene
from usflow.sim.location import draw_location

CONFIG = PhantomConfig()
SEEDS = range(40)


@pytest.fixture(scope="module")
def locations():
    return [draw_location(seed, CONFIG) for seed in SEEDS]


# Location attribute → the config range it is drawn from
DRAWN = {
    "skin.modulus_kpa": "skin_modulus_kpa",
    "fat.modulus_kpa": "fat_modulus_kpa",
    "muscle.modulus_kpa": "muscle_modulus_kpa",
    "skin.stiffening": "stiffening",
    "fat.stiffening": "stiffening",
    "muscle.stiffening": "stiffening",
    "vein.pressure_kpa": "vein_pressure_kpa",
    "vein.collapse_stiffness_kpa": "vein_collapse_stiffness_kpa",
    "artery.pressure_kpa": "artery_pressure_kpa",
    "artery.collapse_stiffness_kpa": "artery_collapse_stiffness_kpa",
    "probe_width_mm": "probe_width_mm",
    "tilt_deg": "tilt_deg",
    "friction": "friction",
    "lateral_bulge": "lateral_bulge",
    "palpation_x_mm": "palpation_x_mm",
    "elevation_drift_mm_per_n": "elevation_drift_mm_per_n",
}


def _get(obj, dotted: str) -> float:
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return float(obj)


@pytest.mark.parametrize("attribute", DRAWN)
def test_each_mechanical_parameter_varies_within_its_range(locations, attribute):
    lo, hi = getattr(CONFIG, DRAWN[attribute])
    values = np.array([_get(loc, attribute) for loc in locations])
    assert values.min() >= lo and values.max() <= hi
    assert np.ptp(values) > 0.6 * (hi - lo)  # 40 uniform draws span most of the range
    if lo > 0:
        assert values.max() / values.min() > 1.5 if hi / lo >= 2 else True


def test_moduli_span_at_least_a_factor_two(locations):
    for tissue in ("skin", "fat", "muscle"):
        moduli = [getattr(loc, tissue).modulus_kpa for loc in locations]
        assert max(moduli) / min(moduli) >= 2.0


def test_anatomy_varies_within_its_ranges():
    scenes = [PhantomScene(seed, PhantomConfig(image_size=64)) for seed in range(24)]
    lo_fat, hi_fat = CONFIG.fat_thickness_mm
    fat = np.array([np.mean(s.anatomy.fat_bottom_mm - s.anatomy.skin_bottom_mm) for s in scenes])
    assert fat.min() > lo_fat - 1.6 and fat.max() < hi_fat + 1.6 and np.ptp(fat) > 0.5 * (hi_fat - lo_fat)
    veins = [s.anatomy.vessels[0] for s in scenes]
    assert all(v.kind == "vein" for v in veins)
    diameters = np.array([v.a_mm + v.b_mm for v in veins])  # ≈ diameter
    assert diameters.min() >= 0.85 * CONFIG.vein_diameter_mm[0] and diameters.max() <= 1.15 * CONFIG.vein_diameter_mm[1]
    assert np.ptp(diameters) > 3.0
    # the femoral pair sits anywhere across the field of view around the palpation position
    offsets = np.array([(s.anatomy.vessels[0].x_mm + s.anatomy.vessels[1].x_mm) / 2 - s.location.palpation_x_mm
                        for s in scenes])
    lo, hi = CONFIG.vessel_offset_mm
    assert offsets.min() >= lo and offsets.max() <= hi and np.ptp(offsets) > 0.6 * (hi - lo)
    depths = np.array([v.y_mm for v in veins])
    assert depths.min() >= CONFIG.vessel_depth_mm[0] and np.ptp(depths) > 6.0


@pytest.fixture(scope="module")
def tilted_scenes():
    """Locations with the largest tilts and far off-centre palpation positions."""
    chosen = sorted(SEEDS, key=lambda seed: -abs(draw_location(seed, CONFIG).tilt_deg))[:2]
    return [PhantomScene(seed) for seed in chosen]


@pytest.mark.parametrize("probe_offset_mm", [0.0, -15.0])
def test_ground_truth_is_exact_for_tilted_and_off_centre_probes(tilted_scenes, probe_offset_mm):
    for scene in tilted_scenes:
        assert abs(scene.location.tilt_deg) > 7.0
        probe_x = float(np.clip(scene.location.palpation_x_mm + probe_offset_mm, -60.0, 60.0))
        reference = scene.render(2.0, probe_x)
        frame = scene.render(10.0, probe_x, reference=(2.0, probe_x))
        inside = frame.inside_reference
        registered = zncc(warp(reference.image, frame.flow), frame.image, inside)
        assert registered > 0.5 and registered > zncc(reference.image, frame.image, inside) + 0.25
        assert jacobian_determinant(frame.flow).min() > 0.0
        # the inverse map behind the ground truth: φ(φ⁻¹(x)) = x to well under 1e-3 px
        n, dx = CONFIG.image_size, CONFIG.pixel_spacing_mm
        centres = (np.arange(n) + 0.5) * dx
        px, py = (a.ravel() for a in np.meshgrid(centres - CONFIG.field_of_view_mm / 2, centres))
        phi = scene.deformation(10.0, probe_x)
        fx, fy = phi.forward(*phi.inverse(px, py))
        assert np.hypot(fx - px, fy - py).max() / dx < 1e-3


def test_speckle_decorrelates_out_of_plane_as_the_beam_profile_predicts():
    """Moving the probe by d in elevation: the echo correlation of a Gaussian pulse-echo beam exp(−z²/2σ²)
    is ∫w(z)w(z−d)dz / ∫w² = exp(−d²/4σ²) whatever the tissue's echogenicity (random phases). Specular interfaces
    extend in elevation (they do not decorrelate), so they are silenced here."""
    silent = {name: -200.0 for name in ("dermis_line_db", "fascia_db", "deep_fascia_db", "septa_db", "vein_wall_db",
                                        "artery_wall_db", "bone_db")}
    config = dataclasses.replace(CONFIG, elevation_drift_mm_per_n=(0.0, 0.0), elevation_slab_mm=6.0, **silent)
    scene = PhantomScene(11, config)
    sigma = config.elevation_sigma_mm
    base = scene.echo(6.0, elevation_mm=0.0)
    for d in (0.25, 0.5, 0.75, 1.0):
        moved = scene.echo(6.0, elevation_mm=d)
        echo_correlation = abs(np.vdot(base, moved)) / np.sqrt(np.vdot(base, base).real * np.vdot(moved, moved).real)
        assert echo_correlation == pytest.approx(np.exp(-(d**2) / (4 * sigma**2)), abs=0.05)


def test_elevation_outside_the_slab_is_refused():
    scene = PhantomScene(0, PhantomConfig(image_size=64))
    with pytest.raises(ValueError, match="elevation_mm"):
        scene.render(5.0, elevation_mm=10.0)
