"""Needle insertion sequences: layout, determinism, the tip at the end of the bright shaft, ground truth (warp,
NaN on the needle, drag, inversion), curvature classes, visibility against the angle, argument checks."""

import math

import numpy as np
import pytest
from scipy.ndimage import map_coordinates, median_filter
from scipy.spatial import cKDTree

from usflow.flow import warp
from usflow.sim import CURVATURES, PhantomConfig, simulate_needle
from usflow.sim.needle import _invert_motion, _move_points, _Path

# 0.156 mm pixels, as at 256 px over the default 40 mm: the motion is a few pixels, as in full-size frames
SMALL = PhantomConfig(image_size=128, field_of_view_mm=20.0)
COARSE = PhantomConfig(image_size=96)  # the default 40 mm field of view: room for a long, bent shaft


@pytest.fixture(scope="module")
def seq():
    return simulate_needle(5, SMALL, n_frames=6, curvature="medium", angle_deg=45.0)


def _grey(image, points):
    """Bilinear grey levels of ``image`` at x, y pixel ``points`` (K, 2)."""
    return map_coordinates(image.astype(np.float64), [points[:, 1], points[:, 0]], order=1)


def _tangents(shaft):
    t = np.gradient(shaft, axis=0)
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def _nearest_on_shaft(shaft, n):
    """Distance (px) of every pixel to the shaft polyline, the nearest polyline index, and whether the pixel
    lies above the shaft (closer to the probe than the nearest shaft point), each (n, n)."""
    yy, xx = np.mgrid[:n, :n]
    distance, index = cKDTree(shaft).query(np.stack([xx.ravel(), yy.ravel()], -1))
    above = yy.ravel() < shaft[index, 1]
    return distance.reshape(n, n), index.reshape(n, n), above.reshape(n, n)


def test_layout(seq):
    n = SMALL.image_size
    assert seq.kind == "needle" and seq.curvature == "medium" and seq.radius_mm == 100.0 and seq.angle_deg == 45.0
    assert len(seq.frames) == len(seq.shafts) == 6 and seq.tips.shape == (6, 2)
    assert seq.pixel_spacing_mm == SMALL.pixel_spacing_mm and seq.frame_rate_hz == 10.0
    for i, (frame, shaft) in enumerate(zip(seq.frames, seq.shafts)):
        assert frame.image.shape == (n, n) and frame.image.dtype == np.uint8
        assert frame.flow.shape == (n, n, 2) and frame.flow.dtype == np.float32
        assert frame.mask.shape == (n, n) and frame.mask.dtype == np.uint8 and set(np.unique(frame.mask)) == {0, 1}
        assert frame.time_s == pytest.approx(i / 10.0)
        assert np.array_equal(shaft[-1], seq.tips[i])
        steps = np.linalg.norm(np.diff(shaft, axis=0), axis=1)
        assert 0.5 < steps.min() and steps.max() <= 1.0 + 1e-9  # ~1 px apart
        assert min(abs(shaft[0, 0] + 0.5), abs(shaft[0, 0] - (n - 0.5))) < 1.0  # enters at a side border
        assert shaft[0, 1] < n / 2  # near the top
        assert np.all((seq.tips[i] > 0) & (seq.tips[i] < n - 1))


def test_same_arguments_give_identical_arrays_and_seeds_differ():
    one, two = (simulate_needle(7, COARSE, n_frames=3) for _ in range(2))
    for a, b in zip(one.frames, two.frames):
        assert np.array_equal(a.image, b.image) and np.array_equal(a.mask, b.mask)
        assert np.array_equal(a.flow, b.flow, equal_nan=True)
    assert np.array_equal(one.tips, two.tips) and (one.curvature, one.angle_deg) == (two.curvature, two.angle_deg)
    other = simulate_needle(8, COARSE, n_frames=3)
    assert not np.array_equal(one.frames[-1].image, other.frames[-1].image)


def test_drawn_defaults_are_in_range_and_the_tip_advances_along_the_shaft():
    seq = simulate_needle(11, COARSE)
    assert 50 <= len(seq.frames) <= 80 and seq.curvature in CURVATURES and 30.0 <= seq.angle_deg <= 60.0
    last = seq.shafts[-1]
    distance, index = cKDTree(last).query(seq.tips)
    assert distance.max() < 0.5  # every tip lies on the final shaft (up to the probe jitter)
    arclength = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(last, axis=0), axis=1))])
    position = arclength[index] + np.einsum("kc,kc->k", seq.tips - last[index], _tangents(last)[index])
    assert np.all(np.diff(position) > 0)  # and moves forward along it, frame after frame
    length_mm = arclength[-1] * seq.pixel_spacing_mm
    assert 20.0 < length_mm < 36.0  # a few centimetres


def test_the_tip_is_bright_and_lies_at_the_end_of_the_bright_shaft(seq):
    for frame, shaft, tip in zip(seq.frames[1:], seq.shafts[1:], seq.tips[1:]):
        image = frame.image
        yy, xx = np.mgrid[: image.shape[0], : image.shape[1]]
        near_tip = np.hypot(xx - tip[0], yy - tip[1]) <= 2.0
        tissue = np.median(image[frame.flow_defined])
        assert image[near_tip].max() > tissue + 80  # a bright point
        direction = _tangents(shaft)[-1]
        behind = _grey(image, tip - np.arange(4, 13)[:, None] * direction)  # on the shaft
        beyond = _grey(image, tip + np.arange(4, 13)[:, None] * direction)  # ahead of the tip, in tissue
        assert beyond.mean() < behind.mean() - 30 and beyond.mean() < image[near_tip].max() - 80
        normal = np.array([-direction[1], direction[0]])
        on_line = _grey(image, shaft[len(shaft) // 4 : -4])
        beside = _grey(image, shaft[len(shaft) // 4 : -4] - 12 * normal * np.sign(normal[1]))  # 1.9 mm above
        assert on_line.mean() > beside.mean() + 40  # the bright line runs along the polyline


def test_ground_truth_is_nan_on_the_needle_and_defined_elsewhere(seq):
    n = SMALL.image_size
    for frame, shaft in zip(seq.frames, seq.shafts):
        undefined = ~frame.flow_defined
        assert np.array_equal(np.isnan(frame.flow[..., 0]), np.isnan(frame.flow[..., 1]))  # both channels
        assert undefined[frame.mask == 1].all()
        inside = np.all((shaft >= 0) & (shaft <= n - 1), axis=1)
        pixels = np.rint(shaft[inside]).astype(int)
        assert undefined[pixels[:, 1], pixels[:, 0]].all() and frame.mask[pixels[:, 1], pixels[:, 0]].all()
        tail = np.rint(shaft[inside] + [0.0, 8.0]).astype(int)  # 1.25 mm below: the reverberation tail
        tail = tail[tail[:, 1] < n]
        assert undefined[tail[:, 1], tail[:, 0]].all()
        distance, _, above = _nearest_on_shaft(shaft, n)
        assert frame.flow_defined[above & (distance > 12)].mean() > 0.95  # above the needle: defined
    assert seq.frames[0].flow_defined.mean() > 0.8


def test_ground_truth_warps_frame_0_onto_the_last_frames(seq):
    first = seq.frames[0].image.astype(np.float32)
    for frame, shaft in zip(seq.frames[-2:], seq.shafts[-2:]):  # drag and probe jitter of 1-2 px
        distance, _, above = _nearest_on_shaft(shaft, SMALL.image_size)
        away = frame.flow_defined & above & (distance > 11)  # above the needle (no shadow), beside its band
        image, flow = frame.image.astype(np.float32), np.nan_to_num(frame.flow)
        error, identity, reversed_ = (np.abs(warp(first, f) - image)[away].mean() for f in (flow, 0 * flow, -flow))
        assert away.mean() > 0.3 and error < 0.5 * identity and error < 0.4 * reversed_, (error, identity, reversed_)


def test_the_needle_drags_the_tissue_along_the_insertion_direction(seq):
    frame, shaft = seq.frames[-1], seq.shafts[-1]
    distance, index, above = _nearest_on_shaft(shaft, SMALL.image_size)
    along = np.einsum("hwc,hwc->hw", np.nan_to_num(frame.flow), _tangents(shaft)[index])
    defined = frame.flow_defined & above & (index > 5) & (index < len(shaft) - 5)  # beside the shaft, not its ends
    near, far = defined & (distance > 12) & (distance < 16), defined & (distance > 45) & (distance < 55)
    # flow_i(x) points to where the tissue was in frame 0: behind, against the insertion direction
    assert along[near].mean() < along[far].mean() - 0.5
    assert np.nanmax(np.abs(frame.flow)) < 5.0  # a few pixels at most


def test_fixed_point_inversion_of_the_tissue_motion_is_exact():
    rng = np.random.default_rng(0)
    for kappa in (0.0, 1 / 60, -1 / 100):
        path = _Path(-1.0, -20.0, 4.0, math.radians(40.0), kappa)
        params = path.kernel_params(30.0, 0.4, 3.0, np.array([0.1, -0.05]))  # strongest drag, shortest decay
        rest_x, rest_y = rng.uniform(-20, 20, 20000), rng.uniform(0, 40, 20000)
        x, y = np.empty_like(rest_x), np.empty_like(rest_y)
        _move_points(rest_x, rest_y, params, x, y)
        back_x, back_y = np.empty_like(x), np.empty_like(y)
        residual_mm = _invert_motion(x, y, params, back_x, back_y)
        assert residual_mm < 1e-6 and np.abs(np.hypot(back_x - rest_x, back_y - rest_y)).max() < 1e-6
        assert np.hypot(x - rest_x - 0.1, y - rest_y + 0.05).max() > 0.35  # the drag was there to invert


def _radius_mm(points):
    """Radius (mm) of the least-squares circle through points (K, 2) mm (Kåsa fit; not for a straight line)."""
    a = np.column_stack([points, np.ones(len(points))])
    d, e, f = np.linalg.lstsq(a, -(points**2).sum(1), rcond=None)[0]
    return math.sqrt(d * d / 4 + e * e / 4 - f)


def _chord_frame(points):
    """Points (K, 2) as (along, across) their end-to-end chord."""
    chord = points[-1] - points[0]
    chord = chord / np.linalg.norm(chord)
    relative = points - points[0]
    return relative @ chord, relative @ np.array([-chord[1], chord[0]])


def _curvature_per_mm(points_mm):
    """|Curvature| (1/mm) of points (K, 2) mm from a parabola fitted across their chord (2 × its x² term)."""
    along, across = _chord_frame(points_mm)
    return abs(2.0 * np.polyfit(along, across, 2)[0])


def test_curvature_classes_differ_in_the_rendered_shaft():
    measured = {}
    for curvature in CURVATURES:
        seq = simulate_needle(2, COARSE, n_frames=2, curvature=curvature, angle_deg=45.0)
        shaft, image, spacing = seq.shafts[-1], seq.frames[-1].image, seq.pixel_spacing_mm
        if curvature == "straight":
            assert np.abs(_chord_frame(shaft)[1]).max() < 1e-6
        else:
            assert _radius_mm(shaft * spacing) == pytest.approx(seq.radius_mm, rel=0.01)
        k = len(shaft) // 10
        middle, t = shaft[k:-k], _tangents(shaft)[k:-k]
        normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
        offsets = np.linspace(-1.5, 1.5, 16)  # across the line, clear of the reverberations below
        profiles = np.stack([_grey(image, middle + o * normal) for o in offsets], axis=1)
        across = median_filter(offsets[profiles.argmax(1)], size=5)  # the brightest point across the line
        measured[curvature] = _curvature_per_mm((middle + across[:, None] * normal) * spacing)
    curvatures = [measured[c] for c in CURVATURES]
    assert curvatures[0] < 1 / 1000 and np.all(np.diff(curvatures) > 0.002), measured
    assert measured["large"] == pytest.approx(1 / 60, rel=0.2)


def test_shaft_visibility_falls_with_the_insertion_angle():
    brightness = []
    for angle in (30.0, 60.0):
        seq = simulate_needle(4, COARSE, n_frames=2, curvature="straight", angle_deg=angle)
        shaft = seq.shafts[-1]
        brightness.append(_grey(seq.frames[-1].image, shaft[len(shaft) // 5 : -4]).mean())
    assert brightness[0] > brightness[1] + 15, brightness


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"config": "small"}, "config"),
        ({"n_frames": 1}, "n_frames"),
        ({"n_frames": 2.5}, "n_frames"),
        ({"curvature": "huge"}, "curvature"),
        ({"angle_deg": 20.0}, "angle_deg"),
        ({"angle_deg": 75.0}, "angle_deg"),
        ({"angle_deg": "steep"}, "angle_deg"),
        ({"angle_deg": float("nan")}, "angle_deg"),
        ({"frame_rate_hz": 0.0}, "frame_rate_hz"),
        ({"frame_rate_hz": float("inf")}, "frame_rate_hz"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs, name):
    arguments = {"seed": 0, "config": COARSE, "n_frames": 2} | kwargs
    with pytest.raises(ValueError, match=name):
        simulate_needle(arguments.pop("seed"), arguments.pop("config"), **arguments)
