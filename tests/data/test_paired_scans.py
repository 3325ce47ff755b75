"""Paired scans (thesis Section 5.3.2): one sweep per location repeated at several forces at identical probe
positions, written as one force sequence per position, split by location."""

import json

import numpy as np
import pytest

from usflow.data.format import read_dataset
from usflow.data.generate import generate_dataset, generate_fresh_test_set
from usflow.sim import PhantomConfig, simulate_scanning_paired

CONFIG = PhantomConfig(image_size=64)


@pytest.fixture(scope="module")
def sweep():
    return simulate_scanning_paired(3, CONFIG, n_positions=3, step_mm=2.0, forces=[2.0, 10.0, 22.0])


def test_every_position_is_rendered_at_every_force_at_one_probe_position(sweep):
    assert len(sweep) == 3 and all(seq.kind == "scanning_paired" and seq.seed == 3 for seq in sweep)
    for seq in sweep:
        assert [f.force_n for f in seq.frames] == [2.0, 10.0, 22.0]
        assert len({f.probe_x_mm for f in seq.frames}) == 1
    xs = [seq.frames[0].probe_x_mm for seq in sweep]
    assert np.allclose(np.diff(xs), 2.0)


def test_ground_truth_is_relative_to_the_first_force_and_the_vessels_compress(sweep):
    seq = sweep[1]
    assert np.all(seq.frames[0].flow == 0) and np.nanmax(np.abs(seq.frames[2].flow)) > 1.0
    vein = [int((f.mask == 1).sum()) for f in seq.frames]
    assert vein[0] > vein[2]  # the vein is compressed by the probe


@pytest.mark.parametrize("kwargs, name", [({"n_positions": 0}, "n_positions"), ({"step_mm": 0.0}, "step_mm"),
                                          ({"forces": []}, "forces"), ({"forces": [2.0, 99.0]}, "forces"),
                                          ({"step_mm": 90.0}, "sweep")])
def test_bad_arguments_are_one_line_errors(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate_scanning_paired(0, CONFIG, **kwargs)


def test_the_dataset_has_one_force_sequence_per_position_split_by_location(tmp_path):
    root = generate_dataset(tmp_path / "paired", kind="scanning_paired", n_sequences=2, image_size=64,
                            splits={"train": 0.5, "val": 0.5}, progress=False,
                            sequence_kwargs={"n_positions": 2, "forces": [2.0, 10.0]})
    ds = read_dataset(root)
    assert ds.info.kind == "scanning_paired"
    train, val = ds.split("train"), ds.split("val")
    assert [s.name for s in train] == ["scanning_paired_0000_p00", "scanning_paired_0000_p01"]
    assert [s.name for s in val] == ["scanning_paired_0001_p00", "scanning_paired_0001_p01"]
    seq = train[1]
    assert list(seq.force_n) == [2.0, 10.0] and seq.has_masks and seq.has_flow and np.ptp(seq.probe_x_mm) == 0
    facts = json.loads((seq.path / "sequence.json").read_text())
    assert facts == {"kind": "scanning_paired", "location": "scanning_paired_0000", "seed": 0, "position": 1}


def test_the_fresh_test_set_renders_every_requested_force(tmp_path):
    forces = [2.0, 12.0, 22.0]
    root = generate_fresh_test_set(tmp_path / "fresh", kind="scanning_paired", n_locations=1, image_size=64,
                                   sequence_kwargs={"n_positions": 2, "forces": forces}, progress=False)
    test = read_dataset(root).split("test")
    assert len(test) == 2 and all(list(seq.force_n) == forces for seq in test)
