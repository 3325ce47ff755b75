"""Scene: reproducibility, seeds, noise, lateral extent, image sizes, scanning ground truth."""

import numpy as np
import pytest

from usflow.eval.metrics import zncc
from usflow.flow import warp
from usflow.sim import PhantomConfig, PhantomScene, simulate_scanning


def _same(f, g):
    return all(np.array_equal(getattr(f, k), getattr(g, k)) for k in ("image", "mask", "flow"))


def test_render_is_reproducible_and_order_independent():
    one, two = PhantomScene(5), PhantomScene(5)
    a10, a22 = one.render(10.0), one.render(22.0, 3.0)
    b22, b10 = two.render(22.0, 3.0), two.render(10.0)
    assert _same(a10, b10) and _same(a22, b22)


def test_different_seeds_give_different_anatomies():
    scenes = [PhantomScene(seed) for seed in range(4)]
    veins = {(round(s.anatomy.vessels[0].x_mm, 3), round(s.anatomy.vessels[0].a_mm, 3)) for s in scenes}
    assert len(veins) == 4
    assert len({s.anatomy.bone is None for s in scenes}) == 2  # bone is optional
    first, second = scenes[0].render(2.0), scenes[1].render(2.0)
    assert not np.array_equal(first.mask, second.mask)


def test_electronic_noise_is_independent_per_frame():
    scene = PhantomScene(5)
    a, b = scene.render(10.0, time_s=0.0), scene.render(10.0, time_s=0.1)
    assert np.array_equal(a.mask, b.mask) and np.array_equal(a.flow, b.flow)
    diff = np.abs(a.image.astype(int) - b.image.astype(int))
    assert 0 < diff.mean() < 3  # small noise, different in each frame


def test_anatomy_extends_well_beyond_the_field_of_view():
    scene = PhantomScene(4)
    for probe_x in (-60.0, -35.0, 35.0, 60.0):
        frame = scene.render(8.0, probe_x, reference=(8.0, probe_x))
        assert frame.image[40:200].mean() > 40  # tissue everywhere, no empty borders
        assert frame.image[40:200, :8].mean() > 30 and frame.image[40:200, -8:].mean() > 30


def test_small_images_render():
    frame = PhantomScene(0, PhantomConfig(image_size=64)).render(12.0)
    assert frame.image.shape == frame.mask.shape == (64, 64) and frame.flow.shape == (64, 64, 2)
    assert (frame.mask == 1).any() and (frame.mask == 2).any()


@pytest.fixture(scope="module")
def scan():
    return simulate_scanning(7, n_frames=16, force_n=8.0, speed_mm_s=5.0)


def test_scanning_layout(scan):
    xs = np.array([f.probe_x_mm for f in scan.frames])
    assert scan.kind == "scanning" and np.allclose(np.diff(xs), 0.5)
    assert xs.mean() == pytest.approx(PhantomScene(7).location.palpation_x_mm) and all(f.force_n == 8.0 for f in scan.frames)
    assert np.all(scan.frames[0].flow == 0)


def test_scanning_ground_truth_registers(scan):
    ref = scan.frames[0]
    for frame in scan.frames[4::5]:
        overlap = frame.inside_reference
        registered = zncc(warp(ref.image, frame.flow), frame.image, overlap)
        assert registered > 0.6
        assert registered > zncc(ref.image, frame.image, overlap) + 0.3


def test_scanning_tissue_enters_from_the_side(scan):
    last = scan.frames[-1]  # probe 7.5 mm right of the reference: tissue enters on the right
    shift_px = 7.5 / scan.config.pixel_spacing_mm
    assert last.flow[:, :, 0].mean() == pytest.approx(shift_px, rel=0.1)
    inside = last.inside_reference
    assert not inside[:, -10:].any() and inside[:150, :100].all()
