"""Lightning datamodules over a usflow dataset on disk (or the phantom default, generated on first use)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

import lightning as L
from omegaconf import OmegaConf
from torch.utils.data import DataLoader, Dataset

from usflow.data.datasets import ForcePairDataset, ForceSequenceDataset, PairSpec, SegmentationDataset
from usflow.data.format import UltrasoundDataset, read_dataset
from usflow.data.generate import ensure_dataset
from usflow.data.synthetic import SyntheticWarpDataset, WarpDistribution


class UltrasoundDataModule(L.LightningDataModule, ABC):
    """Shared part: where the data is, and loaders. Subclasses say which dataset each split becomes.

    ``root``: a dataset folder in the usflow format. ``None`` means the phantom default: generated
    once under ``default_root`` with ``default_dataset`` (kwargs of
    :func:`usflow.data.generate.generate_dataset`), then reused.
    """

    def __init__(
        self,
        root: str | None = None,
        *,
        default_root: str = "data/phantom_palpation",
        default_dataset: dict | None = None,
        batch_size: int = 4,
        num_workers: int = 0,
    ):
        super().__init__()
        self.root = root
        self.default_root = default_root
        self.default_dataset = _plain(default_dataset or {})
        self.batch_size = batch_size
        self.num_workers = num_workers
        self.dataset: UltrasoundDataset | None = None
        self._splits: dict[str, Dataset] = {}

    @property
    def data_root(self) -> Path:
        return Path(self.root) if self.root is not None else Path(self.default_root)

    def prepare_data(self) -> None:
        if self.root is None:
            ensure_dataset(self.default_root, **self.default_dataset)
        elif not Path(self.root).is_dir():
            raise FileNotFoundError(f"data.root={self.root}: no such folder (expected a usflow dataset)")

    def setup(self, stage: str | None = None) -> None:
        if self.dataset is None:
            self.prepare_data()
            self.dataset = read_dataset(self.data_root)

    def split_dataset(self, split: str) -> Dataset:
        """The dataset of ``split`` ("train", "val", "test"), built once."""
        self.setup()
        if split not in self._splits:
            self._splits[split] = self.build(split)
        return self._splits[split]

    @abstractmethod
    def build(self, split: str) -> Dataset:
        """The dataset of one split, from ``self.dataset`` (already read and validated)."""

    def _loader(self, dataset: Dataset, shuffle: bool) -> DataLoader:
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.split_dataset("train"), shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.split_dataset("val"), shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.split_dataset("test"), shuffle=False)


class RegistrationDataModule(UltrasoundDataModule):
    """Image pairs chosen by force.

    ``train_pairs`` / ``val_pairs``: :class:`PairSpec` kwargs. ``test_pair_sets``: named PairSpecs, one
    test dataloader each (e.g. ``pairs_2N_10N`` and the harder ``pairs_2N_22N``); ``test_set_names`` lists them.
    """

    def __init__(
        self,
        root: str | None = None,
        *,
        train_pairs: dict | None = None,
        val_pairs: dict | None = None,
        test_pair_sets: dict[str, dict] | None = None,
        feature_radius: int | None = None,
        train_crop: int | None = None,
        **kwargs,
    ):
        super().__init__(root, **kwargs)
        self.feature_radius = feature_radius
        self.train_crop = train_crop
        self.train_spec = PairSpec(**_plain(train_pairs or {"deformed_force_n": (4.0, 22.0)}))
        self.val_spec = PairSpec(**_plain(val_pairs or {}))
        sets = test_pair_sets or {"pairs_2N_10N": {}, "pairs_2N_22N": {"deformed_force_n": 22.0}}
        self.test_specs = {name: PairSpec(**_plain(spec)) for name, spec in sets.items()}

    @property
    def test_set_names(self) -> list[str]:
        return list(self.test_specs)

    def build(self, split: str) -> Dataset:
        spec = {"train": self.train_spec, "val": self.val_spec}[split]
        crop = self.train_crop if split == "train" else None
        return ForcePairDataset(self.dataset.split(split), spec, feature_radius=self.feature_radius, crop_size=crop)

    def test_dataloader(self) -> list[DataLoader]:
        self.setup()
        test = self.dataset.split("test")
        return [
            self._loader(ForcePairDataset(test, spec, feature_radius=self.feature_radius), shuffle=False)
            for spec in self.test_specs.values()
        ]


class SyntheticWarpDataModule(RegistrationDataModule):
    """Training on synthetic warps of the train split's frames (images only, :mod:`usflow.data.synthetic`);
    validation and test on the real force pairs, like :class:`RegistrationDataModule`.

    ``warps``: :class:`~usflow.data.synthetic.WarpDistribution` kwargs; ``train_length``: pairs per epoch.
    """

    def __init__(self, root: str | None = None, *, warps: dict | None = None, train_length: int = 20000, warp_seed: int = 0, **kwargs):
        super().__init__(root, **kwargs)
        self.distribution = WarpDistribution(**_plain(warps or {}))
        self.train_length = train_length
        self.warp_seed = warp_seed

    def build(self, split: str) -> Dataset:
        if split != "train":
            return super().build(split)
        return SyntheticWarpDataset(
            self.dataset.split("train"),
            length=self.train_length,
            crop_size=self.train_crop,
            distribution=self.distribution,
            seed=self.warp_seed,
        )


class ForceSequenceDataModule(UltrasoundDataModule):
    """Force-ordered windows (Phy-UGen). ``train_window`` / ``eval_window``: ForceSequenceDataset kwargs
    (thesis: train on 2–10 N, validate on the 10–22 N remainder)."""

    def __init__(self, root: str | None = None, *, train_window: dict | None = None, eval_window: dict | None = None, **kwargs):
        super().__init__(root, **kwargs)
        self.train_window = _plain(train_window or {"length": 6, "force_max_n": 10.0})
        self.eval_window = _plain(eval_window or {"length": 6, "force_min_n": 10.0})

    def build(self, split: str) -> Dataset:
        window = self.train_window if split == "train" else self.eval_window
        return ForceSequenceDataset(self.dataset.split(split), **window)


class SegmentationDataModule(UltrasoundDataModule):
    """Image / vessel-mask samples (U-Net)."""

    def build(self, split: str) -> Dataset:
        return SegmentationDataset(self.dataset.split(split))


def _plain(cfg) -> dict:
    """Hydra DictConfig → plain (JSON-able) dict, top-level lists as tuples (PairSpec force ranges)."""
    cfg = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg
    return {k: tuple(v) if isinstance(v, list) else v for k, v in dict(cfg).items()}
