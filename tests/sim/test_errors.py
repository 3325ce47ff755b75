"""Bad arguments raise ValueError naming the argument."""

import pytest

from usflow.sim import PhantomConfig, PhantomScene, simulate_palpation, simulate_scanning


@pytest.fixture(scope="module")
def scene():
    return PhantomScene(0, PhantomConfig(image_size=64))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"force_n": -1.0}, "force_n"),
        ({"force_n": 31.0}, "force_n"),
        ({"force_n": float("nan")}, "force_n"),
        ({"force_n": 5.0, "probe_x_mm": 61.0}, "probe_x_mm"),
        ({"force_n": 5.0, "reference": (-2.0, 0.0)}, "reference force"),
        ({"force_n": 5.0, "reference": (2.0, 99.0)}, "reference probe_x"),
        ({"force_n": 5.0, "reference": 2.0}, "reference"),
        ({"force_n": None}, "force_n"),
        ({"force_n": 5.0, "time_s": "later"}, "time_s"),
    ],
)
def test_render_rejects_bad_poses(scene, kwargs, name):
    with pytest.raises(ValueError, match=name):
        scene.render(**kwargs)


@pytest.mark.parametrize("size", [100, 56, 0, 63])
def test_image_size_must_be_a_multiple_of_8_and_at_least_64(size):
    with pytest.raises(ValueError, match="image_size"):
        PhantomConfig(image_size=size)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"field_of_view_mm": 0.0}, "field_of_view_mm"), ({"lateral_bulge": 1.0}, "lateral_bulge"),
     ({"vessel_depth_mm": (30.0, 10.0)}, "vessel_depth_mm")],
)
def test_config_rejects_unphysical_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PhantomConfig(**kwargs)


def test_scene_rejects_negative_seed():
    with pytest.raises(ValueError, match="seed"):
        PhantomScene(-1)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_frames": 1}, "n_frames"),
        ({"force_min_n": -1.0}, "force_min_n"),
        ({"force_max_n": 40.0}, "force_max_n"),
        ({"force_min_n": 10.0, "force_max_n": 5.0}, "force_max_n"),
        ({"n_cycles": 0.0}, "n_cycles"),
        ({"frame_rate_hz": -10.0}, "frame_rate_hz"),
    ],
)
def test_palpation_rejects_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate_palpation(0, PhantomConfig(image_size=64), **kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"n_frames": 1}, "n_frames"), ({"speed_mm_s": 500.0}, "scan"), ({"force_n": -3.0}, "force_n")],
)
def test_scanning_rejects_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate_scanning(0, PhantomConfig(image_size=64), **kwargs)
