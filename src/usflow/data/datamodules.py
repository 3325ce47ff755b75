"""Lightning datamodules over a usflow dataset on disk (or the phantom default, generated on first use)."""

from __future__ import annotations

import math

import logging
from abc import ABC, abstractmethod
from pathlib import Path

import lightning as L
from omegaconf import OmegaConf
from torch.utils.data import DataLoader, Dataset

from usflow.baselines.base import Registrar
from usflow.data.datasets import ForcePairDataset, ForceSequenceDataset, PairSpec, RandomPairSwap, SegmentationDataset
from usflow.data.format import SequenceInfo, UltrasoundDataset, read_dataset
from usflow.data.generate import (
    default_dataset_name,
    fresh_test_set_name,
    generate_dataset,
    generate_fresh_test_set,
    is_simulated,
    recorded_simulator_version,
)
from usflow.data.image_crops import ImageCrops
from usflow.data.known_motion import KnownMotion, KnownMotionDataset
from usflow.data.sampling import ResumableDataLoader
from usflow.data.segmentation_sets import SYNTHETIC_SETS, TRAINING_SETS, training_set
from usflow.data.synthesis import RegisteredWindows, SynthesisLocations
from usflow.data.synthetic import SyntheticWarpDataset, WarpDistribution
from usflow.data.teacher import teacher_labels
from usflow.data.textures import TextureMotionDataset, WithTexturePairs
from usflow.sim import SIMULATOR_VERSION

log = logging.getLogger(__name__)


class UltrasoundDataModule(L.LightningDataModule, ABC):
    """Shared part: where each split's data is, and loaders. Subclasses say which dataset each split becomes.

    Where the splits come from (the benchmark's data protocol, :mod:`usflow.data.generate`):

    - ``root`` set: a dataset folder in the usflow format gives train, val and test (``test_root``, when
      set, gives the test split instead).
    - ``root`` ``None``: the phantom default. Train and val come from ``default_root`` (``None``:
      ``<data_dir>/phantom_v<simulator version>_<kind>_n<n>_<size>px_seed<seed>``), simulated once with
      ``default_dataset`` (kwargs of :func:`~usflow.data.generate.generate_dataset`) at the data ``seed``.
      Test comes from the fresh test set at ``fresh_test_root`` (``None``:
      ``<data_dir>/phantom_v<version>_<kind>_fresh_test_n<n>_<size>px``): ``fresh_test_locations`` reserved
      locations of the same kind, size and sequence kwargs, one set for every data seed, simulated once
      (:func:`~usflow.data.generate.generate_fresh_test_set`); ``fresh_test_dataset`` (``kind``,
      ``sequence_kwargs``) simulates it with other settings than the default's (e.g. paired scans at every
      force 2–22 N); or from ``test_root`` when set.

    ``train_fraction``: train on the first fraction of the train split's sequences (e.g. 0.1: fine-tuning on a
    tenth of a task's videos). The data ``seed`` fixes the benchmark's data; the training seed (``train.py seed=``)
    does not touch it. Every choice (hyper-parameters, checkpoints, stages) is made on the val split; the test split, the fresh
    test set above all, is only reported, never used for a choice.
    """

    def __init__(
        self,
        root: str | None = None,
        *,
        seed: int = 0,
        data_dir: str = "data",
        default_root: str | None = None,
        default_dataset: dict | None = None,
        fresh_test_root: str | None = None,
        fresh_test_locations: int = 24,
        fresh_test_dataset: dict | None = None,
        test_root: str | None = None,
        batch_size: int = 4,
        num_workers: int = 0,
        train_fraction: float = 1.0,
    ):
        super().__init__()
        default_dataset = _plain(default_dataset or {})
        if "seed" in default_dataset:
            raise ValueError("default_dataset: has a 'seed'; set the data seed with seed= (data.seed) instead")
        if not 0.0 < train_fraction <= 1.0:
            raise ValueError(f"train_fraction: expected a fraction in (0, 1], got {train_fraction}")
        self.train_fraction = float(train_fraction)
        self.root = root
        self.test_root = test_root
        self.default_dataset = {**default_dataset, "seed": seed}
        self.default_root = Path(default_root or Path(data_dir) / default_dataset_name(**self.default_dataset))
        shared = {k: v for k, v in self.default_dataset.items() if k in ("kind", "image_size", "sequence_kwargs")}
        shared.update({k: v for k, v in _plain(fresh_test_dataset or {}).items() if k in ("kind", "sequence_kwargs")})
        self.fresh_test = {**shared, "n_locations": fresh_test_locations}  # generate_fresh_test_set kwargs
        self.fresh_test_root = Path(fresh_test_root or Path(data_dir) / fresh_test_set_name(**self.fresh_test))
        self.batch_size = batch_size
        self.num_workers = num_workers
        self.dataset: UltrasoundDataset | None = None  # train and val (and test when it comes from root)
        self.test_dataset: UltrasoundDataset | None = None  # where the test split comes from
        self._splits: dict[str, Dataset] = {}

    @property
    def data_root(self) -> Path:
        """The folder of the train and val splits."""
        return Path(self.root) if self.root is not None else self.default_root

    @property
    def test_data_root(self) -> Path:
        """The folder of the test split: ``test_root``, else ``root``, else the fresh test set."""
        if self.test_root is not None:
            return Path(self.test_root)
        return Path(self.root) if self.root is not None else self.fresh_test_root

    def prepare_data(self) -> None:
        for key, folder in (("data.root", self.root), ("data.test_root", self.test_root)):
            if folder is not None and not Path(folder).is_dir():
                raise FileNotFoundError(f"{key}={folder}: no such folder (expected a usflow dataset)")
        if self.root is None:
            generate_dataset(self.default_root, reuse=True, **self.default_dataset)
        if self.root is None and self.test_root is None:
            generate_fresh_test_set(self.fresh_test_root, reuse=True, **self.fresh_test)

    def setup(self, stage: str | None = None) -> None:
        if self.dataset is None:
            self.prepare_data()
            self.dataset = _read(self.data_root)
            same = self.test_data_root == self.data_root
            self.test_dataset = self.dataset if same else _read(self.test_data_root)
            log.info("data: train and val from %s, test from %s", self.data_root, self.test_data_root)
            if "test" not in self.test_dataset.sequences:
                log.warning("%s: no test split; testing needs data.test_root=DIR (e.g. a fresh test set, "
                            "generate.py fresh_test=true)", self.test_data_root)

    def split_sequences(self, split: str) -> list[SequenceInfo]:
        """The sequences of ``split`` ("train", "val", "test"), each from its own folder (see the class); of
        "train", the first ``train_fraction`` of them (at least one)."""
        self.setup()
        sequences = (self.test_dataset if split == "test" else self.dataset).split(split)
        if split == "train":
            sequences = sequences[: max(1, math.ceil(self.train_fraction * len(sequences)))]
        return sequences

    def split_dataset(self, split: str) -> Dataset:
        """The dataset of ``split`` ("train", "val", "test"), built once."""
        self.setup()
        if split not in self._splits:
            self._splits[split] = self.build(split)
        return self._splits[split]

    @abstractmethod
    def build(self, split: str) -> Dataset:
        """The dataset of one split, from :meth:`split_sequences` (already read and validated)."""

    def _loader(self, dataset: Dataset, shuffle: bool) -> DataLoader:
        """Batches in an order and with item randomness fixed by the training seed, resumable mid-epoch."""
        return ResumableDataLoader(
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
    ``known_motion``: :class:`~usflow.data.known_motion.KnownMotion` kwargs (``{}``: the defaults) to add a
    known-motion pair to every training item (self-supervision); ``None``: none. ``teacher``: a
    :class:`~usflow.baselines.base.Registrar` whose flows of the whole training pairs become their pseudo-labels
    (``teacher_flow``, ``teacher_valid``; :mod:`usflow.data.teacher`), computed once at set-up; ``None``: none.
    ``train_swap``: the probability that a training pair is presented reversed (:class:`RandomPairSwap`; 0: never).
    ``known_motion_images``: ``"crops"`` (the known-motion pair is made from the item's own crop) or
    ``"textures"`` (from a generated texture, moved as in pre-training: :class:`~usflow.data.textures.WithTexturePairs`;
    ``known_motion`` must then be ``{}``). ``known_motion_files``: scanner images (DICOM or video paths, or
    ``pydicom-data:<name>``; :mod:`usflow.data.image_crops`) from whose crops a share ``known_motion_file_probability``
    of the known-motion pairs is made instead of the item's own crop (real speckle, no ground truth needed).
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
        known_motion: dict | None = None,
        teacher: Registrar | None = None,
        train_swap: float = 0.0,
        known_motion_images: str = "crops",
        known_motion_files: list[str] | None = None,
        known_motion_file_probability: float = 0.5,
        **kwargs,
    ):
        super().__init__(root, **kwargs)
        if known_motion_images not in ("crops", "textures"):
            raise ValueError(f"known_motion_images: expected 'crops' or 'textures', got {known_motion_images!r}")
        if known_motion_images == "textures" and (known_motion is None or _plain(known_motion)):
            raise ValueError("known_motion: texture pairs are moved as in pre-training; set data.known_motion={} with known_motion_images=textures")
        if known_motion_images == "textures":
            _check_texture_crop(train_crop)
        self.known_motion_images = known_motion_images
        if known_motion_files and (known_motion is None or known_motion_images != "crops" or train_crop is None):
            raise ValueError("known_motion_files: they replace the item's own crop in known-motion pairs; set "
                             "data.known_motion (e.g. {}), data.known_motion_images=crops and data.train_crop")
        if not 0.0 <= known_motion_file_probability <= 1.0:
            raise ValueError(f"known_motion_file_probability: expected a probability in [0, 1], got {known_motion_file_probability}")
        self.known_motion_files = list(known_motion_files or [])
        self.known_motion_file_probability = float(known_motion_file_probability)
        if teacher is not None and not isinstance(teacher, Registrar):
            raise ValueError(f"teacher: expected a registrar (a config with _target_), got {type(teacher).__name__}")
        self.teacher = teacher
        if not 0.0 <= train_swap <= 1.0:
            raise ValueError(f"train_swap: expected a probability in [0, 1], got {train_swap}")
        self.train_swap = float(train_swap)
        self.feature_radius = feature_radius
        self.train_crop = train_crop
        self.known_motion = None if known_motion is None else KnownMotion(**_plain(known_motion))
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
        sequences = self.split_sequences(split)
        labels = None
        if split == "train" and self.teacher is not None:
            labels = teacher_labels(ForcePairDataset(sequences, spec), self.teacher)
        pairs = ForcePairDataset(sequences, spec, feature_radius=self.feature_radius, crop_size=crop, extras=labels)
        if split == "train" and self.train_swap > 0:
            pairs = RandomPairSwap(pairs, self.train_swap)
        if split != "train" or self.known_motion is None:
            return pairs
        if self.known_motion_images == "textures":
            return WithTexturePairs(pairs, TextureMotionDataset(length=2**31 - 1, size=self.train_crop))
        if not self.known_motion_files:
            return KnownMotionDataset(pairs, self.known_motion)
        images = ImageCrops(self.known_motion_files, self.train_crop)
        return KnownMotionDataset(pairs, self.known_motion, images=images, image_probability=self.known_motion_file_probability)

    def test_dataloader(self) -> list[DataLoader]:
        test = self.split_sequences("test")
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
        if kwargs.get("teacher") is not None:
            raise ValueError("teacher: synthetic warps carry their own flows; teachers label force pairs (data=palpation_pairs)")
        super().__init__(root, **kwargs)
        self.distribution = WarpDistribution(**_plain(warps or {}))
        self.train_length = train_length
        self.warp_seed = warp_seed

    def build(self, split: str) -> Dataset:
        if split != "train":
            return super().build(split)
        return SyntheticWarpDataset(
            self.split_sequences("train"),
            length=self.train_length,
            crop_size=self.train_crop,
            distribution=self.distribution,
            seed=self.warp_seed,
        )


class TextureMotionDataModule(RegistrationDataModule):
    """Training on known-motion pairs of generated textures (:mod:`usflow.data.textures`: no frame of any
    dataset is used); validation and test on the force pairs, like :class:`RegistrationDataModule`.

    ``train_length``: pairs per epoch; ``texture_seed``: seeds the pairs; ``jitter``: photometric jitter;
    ``fluid_probability``: how often a texture has a large anechoic region.
    """

    def __init__(self, root: str | None = None, *, train_length: int = 20000, texture_seed: int = 0, jitter: float = 0.15,
                 fluid_probability: float = 0.0, **kwargs):
        for name in ("teacher", "known_motion"):
            if kwargs.get(name) is not None:
                raise ValueError(f"{name}: texture pairs carry their own flows; it applies to force pairs (data=palpation_pairs)")
        super().__init__(root, **kwargs)
        _check_texture_crop(self.train_crop)
        self.train_length, self.texture_seed, self.jitter = train_length, texture_seed, jitter
        self.fluid_probability = fluid_probability

    def build(self, split: str) -> Dataset:
        if split != "train":
            return super().build(split)
        return TextureMotionDataset(length=self.train_length, size=self.train_crop, jitter=self.jitter,
                                    fluid_probability=self.fluid_probability, seed=self.texture_seed)


class SynthesisDataModule(UltrasoundDataModule):
    """Force-conditioned synthesis (Phy-UGen, K_const; :mod:`usflow.data.synthesis`).

    Train: windows of the train split's frames in rising force (``train_window``:
    :class:`~usflow.data.datasets.ForceSequenceDataset` kwargs; the thesis trains on 2–10 N), with the
    ``registrar``'s flows from each window's first frame. Val and test: whole locations with their 2 N / 10 N pair
    (``pair``: ``reference_force_n``, ``deformed_force_n``, ``tolerance_n``), one location per batch. Everything at
    ``image_size`` px; the registrar runs at the data's own size.
    """

    def __init__(self, root: str | None = None, *, registrar: Registrar, image_size: int = 128,
                 train_window: dict | None = None, pair: dict | None = None, **kwargs):
        super().__init__(root, **kwargs)
        if not isinstance(registrar, Registrar):
            raise ValueError(f"registrar: expected a registrar (a config with _target_), got {type(registrar).__name__}")
        if image_size % 4:
            raise ValueError(f"image_size: Phy-UGen's encoder halves twice; expected a multiple of 4, got {image_size}")
        self.registrar = registrar
        self.image_size = int(image_size)
        self.train_window = _plain(train_window or {"length": 10, "force_max_n": 10.5})
        self.pair = _plain(pair or {})

    def build(self, split: str) -> Dataset:
        sequences = self.split_sequences(split)
        if split == "train":
            return RegisteredWindows(ForceSequenceDataset(sequences, **self.train_window), self.registrar,
                                     image_size=self.image_size)
        return SynthesisLocations(sequences, self.registrar, image_size=self.image_size, **self.pair)

    def val_dataloader(self) -> DataLoader:
        return ResumableDataLoader(self.split_dataset("val"), batch_size=None)

    def test_dataloader(self) -> DataLoader:
        return ResumableDataLoader(self.split_dataset("test"), batch_size=None)


class SegmentationDataModule(UltrasoundDataModule):
    """Image / vessel-mask samples (U-Net). ``image_size``: every split resampled to this height in px
    (:class:`~usflow.data.datasets.SegmentationDataset`); ``None``: as stored.

    ``train_set`` ``None``: every frame of each split. A :data:`~usflow.data.segmentation_sets.TRAINING_SETS` name
    (thesis Table 5.1, on paired scans): the train split is that set, built from the train split's real images and
    the synthetic datasets ``synthetic`` (``{"kconst": DIR, "kvar": DIR, "kvar_flow": DIR}``, each written by ``generate.py``
    from this dataset's train split), with ``elastic`` (``Rand2DElasticd`` kwargs) for the elastic set.
    ``val_forces``: validate on the val frames at these forces only (e.g. the real forces 2 and 10 N, which every
    training set shares); ``None``: every val frame. The test split is always every frame."""

    def __init__(self, root: str | None = None, *, image_size: int | None = None, train_set: str | None = None,
                 synthetic: dict | None = None, elastic: dict | None = None, val_forces: list | None = None, **kwargs):
        super().__init__(root, **kwargs)
        if train_set is not None and train_set not in TRAINING_SETS:
            raise ValueError(f"train_set: expected one of {', '.join(TRAINING_SETS)} or null, got {train_set!r}")
        self.image_size = image_size
        self.train_set = train_set
        self.synthetic = {k: v for k, v in _plain(synthetic or {}).items() if v is not None}
        self.elastic = _plain(elastic or {})
        self.val_forces = None if val_forces is None else [float(f) for f in val_forces]

    def prepare_data(self) -> None:
        super().prepare_data()
        needed = TRAINING_SETS[self.train_set].synthetic if self.train_set else None
        folder = self.synthetic.get(needed)
        if needed is not None and (folder is None or not Path(folder).is_dir()):
            raise FileNotFoundError(
                f"data.synthetic.{needed}={folder}: no such folder (train_set={self.train_set} "
                f"needs it: python generate.py {SYNTHETIC_SETS[needed]} source={self.data_root} out_dir=DIR)")

    def build(self, split: str) -> Dataset:
        if split == "train" and self.train_set is not None:
            spec = TRAINING_SETS[self.train_set]
            synthetic = {} if spec.synthetic is None else {spec.synthetic: _read(Path(self.synthetic[spec.synthetic])).split("train")}
            return training_set(self.train_set, self.split_sequences("train"), synthetic,
                                image_size=self.image_size, elastic=self.elastic)
        forces = self.val_forces if split == "val" else None
        return SegmentationDataset(self.split_sequences(split), image_size=self.image_size, forces=forces)


def _read(root: Path) -> UltrasoundDataset:
    """Read a dataset; one warning line when it was simulated by another simulator version (still used)."""
    dataset = read_dataset(root)
    version = recorded_simulator_version(dataset.info)
    if is_simulated(dataset.info) and version != SIMULATOR_VERSION:
        recorded = "1 (none recorded)" if version is None else version
        log.warning("%s: simulated by simulator version %s, this usflow simulates version %d; using it as given",
                    root, recorded, SIMULATOR_VERSION)
    return dataset


def _check_texture_crop(train_crop: int | None) -> None:
    """Texture pairs are generated at the training crop's size: one must be set."""
    if train_crop is None:
        raise ValueError("train_crop: texture pairs need a size in px (e.g. data.train_crop=128)")


def _plain(cfg) -> dict:
    """Hydra DictConfig → plain (JSON-able) dict, top-level lists as tuples (PairSpec force ranges)."""
    cfg = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg
    return {k: tuple(v) if isinstance(v, list) else v for k, v in dict(cfg).items()}
