"""Dataset generation from the simulator: format, reproducibility, splits, no overwrite, the data protocol
(simulator version, data seeds, the fresh test set of reserved locations), the defaults on first use."""

import json
import logging

import numpy as np
import pytest

from usflow.data.datamodules import RegistrationDataModule
from usflow.data.format import DatasetInfo, read_dataset, read_dataset_info, write_dataset_info
from usflow.data.generate import (
    FRESH_TEST_SEED_BASE,
    SEED_STRIDE,
    fresh_test_seeds,
    generate_dataset,
    generate_fresh_test_set,
    sequence_seeds,
    split_counts,
)
from usflow.sim import SIMULATOR_VERSION

SMALL = dict(n_sequences=3, image_size=64, splits={"train": 0.34, "val": 0.33, "test": 0.33}, progress=False)


def _frames(root):
    ds = read_dataset(root)
    return [seq.load_image(i) for split in ("train", "val", "test") for seq in ds.split(split) for i in range(len(seq))]


def test_generated_palpation_dataset_is_valid_and_reproducible(tmp_path):
    kwargs = dict(SMALL, sequence_kwargs={"n_frames": 4})
    a = generate_dataset(tmp_path / "a", seed=3, **kwargs)
    b = generate_dataset(tmp_path / "b", seed=3, **kwargs)
    c = generate_dataset(tmp_path / "c", seed=4, **kwargs)
    ds = read_dataset(a)
    assert ds.info.image_size == (64, 64) and ds.info.generator["seed"] == 3
    assert ds.info.generator["simulator_version"] == SIMULATOR_VERSION
    assert ds.info.generator["seed_range"] == [3 * SEED_STRIDE, 3 * SEED_STRIDE + 3]
    seq = ds.split("train")[0]
    assert len(seq) == 4 and seq.has_masks and seq.has_flow
    assert seq.force_n[0] == pytest.approx(2.0) and seq.force_n[-1] == pytest.approx(22.0)
    assert all(np.array_equal(x, y) for x, y in zip(_frames(a), _frames(b)))
    assert not all(np.array_equal(x, y) for x, y in zip(_frames(a), _frames(c)))
    assert not (tmp_path / "a.partial").exists()


def test_generated_scanning_dataset_moves_the_probe(tmp_path):
    root = generate_dataset(tmp_path / "scan", kind="scanning", seed=0, sequence_kwargs={"n_frames": 3}, **SMALL)
    seq = read_dataset(root).split("test")[0]
    assert np.all(np.diff(seq.probe_x_mm) > 0) and np.ptp(seq.force_n) < 1e-6


def test_generation_never_overwrites(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(FileExistsError, match="out_dir=.*not empty"):
        generate_dataset(tmp_path / "mine", **SMALL)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"


def test_split_counts_and_bad_kind(tmp_path):
    assert split_counts(30, {"train": 0.7, "val": 0.1, "test": 0.2}) == {"train": 21, "val": 3, "test": 6}
    with pytest.raises(ValueError, match="at least one sequence per split"):
        split_counts(2, {"train": 0.7, "val": 0.1, "test": 0.2})
    with pytest.raises(ValueError, match="kind='mri'"):
        generate_dataset(tmp_path / "x", kind="mri", **SMALL)


def _default_module(tmp_path, **kwargs):
    """A RegistrationDataModule on a tiny phantom default under ``tmp_path`` (2 + 2 locations, 3 frames)."""
    default = dict(kind="palpation", n_sequences=2, image_size=64, sequence_kwargs={"n_frames": 3})
    return RegistrationDataModule(
        None, data_dir=str(tmp_path), default_dataset=default, fresh_test_locations=2,
        test_pair_sets={"t": {"deformed_force_n": 22.0}}, val_pairs={"deformed_force_n": 12.0}, batch_size=1, **kwargs,
    )


def test_default_dataset_and_fresh_test_set_are_generated_on_first_use(tmp_path):
    dm = _default_module(tmp_path)
    batch = next(iter(dm.test_dataloader()[0]))
    assert batch["flow"].shape == (1, 2, 64, 64) and float(batch["force_deformed"]) == pytest.approx(22.0)
    default = tmp_path / f"phantom_v{SIMULATOR_VERSION}_palpation_n2_64px_seed0"
    fresh = tmp_path / f"phantom_v{SIMULATOR_VERSION}_palpation_fresh_test_n2_64px"
    assert dm.data_root == default and dm.test_data_root == fresh
    assert sorted(read_dataset(default).sequences) == ["train", "val"]  # the default holds no test split
    assert [s.path.parent.parent for s in dm.split_sequences("test")] == [fresh, fresh]
    info = read_dataset(fresh).info
    assert info.generator["role"] == "fresh_test" and info.generator["simulator_version"] == SIMULATOR_VERSION
    assert info.generator["seed_range"] == [FRESH_TEST_SEED_BASE, FRESH_TEST_SEED_BASE + 2]
    assert read_dataset(default).info.generator["simulator_version"] == SIMULATOR_VERSION
    assert _default_module(tmp_path).split_sequences("val")[0].path.parent.parent == default  # reused


def test_test_root_replaces_the_fresh_test_set(tmp_path, tiny_dataset):
    dm = _default_module(tmp_path, test_root=str(tiny_dataset))
    assert dm.test_data_root == tiny_dataset and len(dm.split_sequences("test")) == 1
    assert not dm.fresh_test_root.exists()


@pytest.mark.parametrize("recorded", [{"simulator_version": SIMULATOR_VERSION - 1}, {}])
def test_a_default_folder_of_another_simulator_version_is_refused(tmp_path, recorded):
    dm = _default_module(tmp_path)
    info = DatasetInfo(image_size=(64, 64), pixel_spacing_mm=0.2, generator={"name": "usflow.sim", **recorded})
    write_dataset_info(dm.default_root, info)
    old = recorded.get("simulator_version")
    with pytest.raises(FileExistsError) as error:
        dm.setup()
    message = str(error.value)
    assert "\n" not in message and str(dm.default_root) in message
    assert f"simulator_version={old}" in message and f"simulator_version={SIMULATOR_VERSION}" in message
    assert read_dataset_info(dm.default_root) == info  # kept as it was, never deleted or rewritten


def test_a_user_root_of_an_older_simulator_version_is_used_with_a_warning(tiny_dataset, caplog):
    path = tiny_dataset / "dataset.json"
    raw = json.loads(path.read_text())
    path.write_text(json.dumps({**raw, "generator": {"name": "usflow.sim", "simulator_version": 1}}))
    with caplog.at_level(logging.WARNING, logger="usflow.data.datamodules"):
        RegistrationDataModule(str(tiny_dataset)).setup()
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "simulator version 1" in warnings[0] and str(tiny_dataset) in warnings[0]


def test_fresh_test_seeds_are_reserved_from_every_data_seed(tmp_path):
    fresh = fresh_test_seeds(24)
    assert fresh.start == FRESH_TEST_SEED_BASE
    for n in (1, 30, 1000):
        largest = (FRESH_TEST_SEED_BASE - n) // SEED_STRIDE
        assert sequence_seeds(0, n).start >= 0 and sequence_seeds(largest, n).stop <= fresh.start
        with pytest.raises(ValueError, match=f"seed={largest + 1}: .*reserved range"):
            sequence_seeds(largest + 1, n)
    with pytest.raises(ValueError, match=r"seed=10000: .*expected seed ≤ 9999"):
        generate_dataset(tmp_path / "x", seed=10_000, **SMALL)
    with pytest.raises(ValueError, match="seed=-1: expected a non-negative int"):
        generate_dataset(tmp_path / "x", seed=-1, **SMALL)
    assert not (tmp_path / "x").exists()


def test_fresh_test_set_is_one_test_split_of_reserved_locations(tmp_path):
    root = generate_fresh_test_set(tmp_path / "fresh", n_locations=2, image_size=64, sequence_kwargs={"n_frames": 3}, progress=False)
    ds = read_dataset(root)
    assert list(ds.sequences) == ["test"] and [s.name for s in ds.split("test")] == ["palpation_fresh_0000", "palpation_fresh_0001"]
    from usflow.sim import PhantomConfig, simulate_palpation

    expected = simulate_palpation(FRESH_TEST_SEED_BASE + 1, PhantomConfig(image_size=64), n_frames=3).frames[2].image
    assert np.array_equal(np.round(ds.split("test")[1].load_image(2) * 255).astype(np.uint8), expected)
    with pytest.raises(ValueError, match="n_locations=0: expected an int ≥ 1"):
        generate_fresh_test_set(tmp_path / "none", n_locations=0)
