"""Dataset generation from the simulator: format, reproducibility, splits, no overwrite, default on first use."""

import numpy as np
import pytest

from usflow.data.datamodules import RegistrationDataModule
from usflow.data.format import read_dataset
from usflow.data.generate import generate_dataset, split_counts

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


def test_default_dataset_is_generated_on_first_use(tmp_path):
    default = dict(SMALL, kind="palpation", seed=0, sequence_kwargs={"n_frames": 3})
    default.pop("progress")
    dm = RegistrationDataModule(
        None, default_root=str(tmp_path / "phantom"), default_dataset=default,
        test_pair_sets={"t": {"deformed_force_n": 22.0}}, val_pairs={"deformed_force_n": 12.0}, batch_size=1,
    )
    batch = next(iter(dm.test_dataloader()[0]))
    assert (tmp_path / "phantom" / "dataset.json").is_file()
    assert batch["flow"].shape == (1, 2, 64, 64) and float(batch["force_deformed"]) == pytest.approx(22.0)
