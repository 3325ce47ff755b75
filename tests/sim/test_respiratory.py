"""Respiratory lung ultrasound clips: reproducible, exact ground truth, NaN where undefined, the true rate."""

import numpy as np
import pytest

from usflow.flow import jacobian_determinant, warp
from usflow.sim import PhantomConfig, RespiratorySequence, simulate_respiratory
from usflow.sim.respiratory.maps import map_points as _map_points
from usflow.sim.respiratory.scene import _RespiratoryScene

SMALL = PhantomConfig(image_size=96)


def _short(seed, config=SMALL, **kwargs):
    """A clip of ``n_frames`` (default 40) at 10 Hz, the 60 s minimum lifted."""
    kwargs.setdefault("n_frames", 40)
    return simulate_respiratory(seed, config, min_duration_s=0.0, **kwargs)


def _peak(seq: RespiratorySequence):
    """The frame of largest mean ground-truth displacement (peak inhalation)."""
    return max(seq.frames, key=lambda f: np.nanmean(np.linalg.norm(f.flow, axis=-1)))


@pytest.fixture(scope="module")
def lung():
    return _short(0, view="lung", rate_bpm=20.0)


@pytest.fixture(scope="module")
def subcostal():
    return _short(0, view="subcostal", rate_bpm=20.0)


def test_same_seed_same_arrays_and_seeds_differ():
    a, b, c = (_short(seed, n_frames=6) for seed in (3, 3, 4))
    for fa, fb in zip(a.frames, b.frames):
        np.testing.assert_array_equal(fa.image, fb.image)
        np.testing.assert_array_equal(fa.flow, fb.flow)  # NaN positions included
    assert (a.rate_bpm, a.view, a.pleura_depth_px) == (b.rate_bpm, b.view, b.pleura_depth_px)
    assert not np.array_equal(a.frames[0].image, c.frames[0].image)


def test_layout(lung):
    assert isinstance(lung, RespiratorySequence) and lung.kind == "respiratory" and lung.view == "lung"
    assert len(lung.frames) == 40 and lung.frame_rate_hz == 10.0 and lung.rate_bpm == 20.0
    assert lung.pixel_spacing_mm == SMALL.pixel_spacing_mm
    for i, f in enumerate(lung.frames):
        assert f.image.shape == (96, 96) and f.image.dtype == np.uint8
        assert f.flow.shape == (96, 96, 2) and f.flow.dtype == np.float32 and f.mask is None
        assert f.time_s == pytest.approx(i / 10.0)
        assert np.array_equal(np.isnan(f.flow[..., 0]), np.isnan(f.flow[..., 1]))
    assert np.nanmax(np.abs(lung.frames[0].flow)) < 1e-4  # the reference's own flow is zero


@pytest.mark.parametrize("view", ["lung", "subcostal"])
def test_ground_truth_warps_frame_0_onto_peak_inhalation(view):
    seq = _short(1, PhantomConfig(image_size=128), view=view, rate_bpm=20.0)
    first, peak = seq.frames[0].image / 255.0, _peak(seq)
    defined = peak.flow_defined
    target = peak.image / 255.0
    error_gt = np.abs(warp(first, np.nan_to_num(peak.flow)) - target)[defined].mean()
    error_identity = np.abs(first - target)[defined].mean()
    assert np.nanmax(np.linalg.norm(peak.flow, axis=-1)) > 1.5  # pixels: the motion is resolved
    assert error_gt < 0.7 * error_identity


def test_inverse_map_is_exact_and_does_not_fold():
    scene = _RespiratoryScene(2, SMALL, "subcostal", 20.0, 4.0)
    level = float(scene.breathing.amplitudes.max())  # beyond any frame's breathing level
    body_x, body_y = scene.inverse(level)
    x, y = np.empty_like(body_x), np.empty_like(body_y)
    _map_points(body_x, body_y, np.zeros(body_x.size, dtype=bool), level, 0.0, scene.motion.field,
                scene.anatomy.interface, x, y)
    error_px = np.hypot(x - scene.pixel_x, y - scene.pixel_y).max() / SMALL.pixel_spacing_mm
    assert error_px < 1e-6
    assert np.hypot(body_x - scene.pixel_x, body_y - scene.pixel_y).max() > 0.5  # mm: a real deformation
    flow = _peak(_short(2, view="subcostal", rate_bpm=20.0)).flow
    det = jacobian_determinant(np.nan_to_num(flow))[2:-2, 2:-2]
    interior = np.isfinite(flow).all(axis=-1)
    interior = interior[:-4, 2:-2] & interior[4:, 2:-2] & interior[2:-2, :-4] & interior[2:-2, 4:]
    assert det[interior].min() > 0.5


def test_nan_below_the_pleura_not_in_the_chest_wall(lung, subcostal):
    peak = _peak(lung)
    rows = np.arange(96)[:, None]
    centre = slice(24, 72)
    margin = 4.0 / SMALL.pixel_spacing_mm  # the pleura's tilt and curvature over the central half, plus motion
    below = np.broadcast_to(rows > lung.pleura_depth_px + margin, (96, 96))[:, centre]
    assert not peak.flow_defined[:, centre][below].any()
    near_skin = rows[:, 0] < 0.3 * lung.pleura_depth_px
    assert peak.flow_defined[near_skin].mean() > 0.95
    first = lung.frames[0].image.astype(float)
    pleura = first[int(round(lung.pleura_depth_px)) - 1:int(round(lung.pleura_depth_px)) + 2, centre]
    assert pleura.max(axis=0).mean() > 1.5 * first[: int(lung.pleura_depth_px) - 3].mean()  # the bright line
    liver = np.arange(96) > subcostal.pleura_depth_px + margin
    assert _peak(subcostal).flow_defined[liver].mean() > 0.5  # tissue below the diaphragm has ground truth


def test_chest_wall_displacement_has_the_breathing_rate():
    seq = simulate_respiratory(5, PhantomConfig(image_size=64), n_frames=240, frame_rate_hz=4.0)  # 60 s, rate drawn
    assert 8.0 <= seq.rate_bpm <= 30.0
    flows = np.stack([f.flow for f in seq.frames])
    magnitude = np.linalg.norm(flows, axis=-1)
    wall = np.isfinite(magnitude).all(axis=0) & (np.arange(64)[:, None] < seq.pleura_depth_px - 3)
    row, col = np.unravel_index(np.argmax(np.where(wall, magnitude.mean(axis=0), -1.0)), wall.shape)
    signal = magnitude[:, row, col] - magnitude[:, row, col].mean()
    spectrum = np.abs(np.fft.rfft(signal, n=8 * signal.size))
    peak_bpm = np.fft.rfftfreq(8 * signal.size, d=1.0 / seq.frame_rate_hz)[np.argmax(spectrum)] * 60.0
    assert abs(peak_bpm - seq.rate_bpm) < 1.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"config": "small"}, "config"),
        ({"n_frames": 1}, "n_frames"),
        ({"n_frames": 1001}, "n_frames"),
        ({"n_frames": 10.0}, "n_frames"),
        ({"frame_rate_hz": 0.0}, "frame_rate_hz"),
        ({"frame_rate_hz": float("nan")}, "frame_rate_hz"),
        ({"frame_rate_hz": 0.5}, "frame_rate_hz"),
        ({"rate_bpm": 7.9}, "rate_bpm"),
        ({"rate_bpm": 31.0}, "rate_bpm"),
        ({"rate_bpm": "fast"}, "rate_bpm"),
        ({"view": "liver"}, "view"),
        ({"min_duration_s": -1.0}, "min_duration_s"),
    ],
)
def test_bad_arguments_raise_naming_them(kwargs, name):
    arguments = {"seed": 0, "config": SMALL, "n_frames": 4, "min_duration_s": 0.0, **kwargs}
    with pytest.raises(ValueError, match=name):
        simulate_respiratory(arguments.pop("seed"), arguments.pop("config"), **arguments)


def test_clips_shorter_than_60_s_need_a_lower_minimum():
    with pytest.raises(ValueError, match="min_duration_s"):
        simulate_respiratory(0, SMALL, n_frames=599)  # 59.9 s at 10 Hz
    with pytest.raises(ValueError, match="min_duration_s"):
        simulate_respiratory(0, SMALL, n_frames=20, frame_rate_hz=10.0, min_duration_s=2.5)
    assert len(simulate_respiratory(0, SMALL, n_frames=25, frame_rate_hz=10.0, min_duration_s=2.5).frames) == 25
