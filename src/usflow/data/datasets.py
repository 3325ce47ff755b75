"""Torch datasets over sequences in the usflow format.

* :class:`ForcePairDataset` — (reference, deformed) image pairs chosen by probe force, for registration
  (:class:`RandomPairSwap` presents some reversed);
* :class:`ForceSequenceDataset` — force-ordered windows of consecutive frames, for Phy-UGen;
* :class:`SegmentationDataset` — image / vessel-mask samples, for the U-Net.

Images are float32 in [0, 1] with a channel axis; masks int64 ``(H, W)``; flows ``(2, H, W)`` in the
convention of :mod:`usflow.flow` (``deformed(x) ≈ reference(x + flow(x))``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from usflow.data.format import SequenceInfo
from usflow.data.sift import sift_feature_map
from usflow.flow import flow_to_torch, relative_flow
from usflow.data.resample import resize_images, resize_masks


@dataclass(frozen=True)
class PairSpec:
    """Which frames make a pair.

    ``reference_force_n``: the reference is the frame nearest this force (within ``tolerance_n``), or
    ``[low, high]``: every frame in the range is a reference in turn, paired with each frame that
    ``deformed_force_n`` picks under a larger force (each two frames once, the lighter one as reference;
    ``train_swap`` of :class:`~usflow.data.datamodules.RegistrationDataModule` gives the other way).
    ``deformed_force_n``: a force (nearest frame within tolerance) or ``[low, high]`` (every frame in
    the range, one pair each). A frame is never paired with itself.
    ``frame_gap``: instead of forces, every row ``t`` as the deformed frame with row ``t + frame_gap`` as its
    reference (videos without probe force, e.g. needle insertions: the reference is the later frame).
    """

    reference_force_n: float | tuple[float, float] = 2.0
    deformed_force_n: float | tuple[float, float] = 10.0
    tolerance_n: float = 1.0
    frame_gap: int | None = None

    def __post_init__(self):
        if self.frame_gap is not None and not (isinstance(self.frame_gap, int) and self.frame_gap >= 1):
            raise ValueError(f"frame_gap: expected an int >= 1 (or null: pairs by force), got {self.frame_gap!r}")
        for name in ("reference_force_n", "deformed_force_n"):
            target = getattr(self, name)
            if isinstance(target, Sequence) and not (len(target) == 2 and target[0] <= target[1]):
                raise ValueError(f"{name}: expected a force or [low, high] with low <= high, got {target!r}")
        if self.tolerance_n < 0:
            raise ValueError(f"tolerance_n: expected >= 0, got {self.tolerance_n}")


def nearest_frame(forces: np.ndarray, target: float, tolerance: float) -> int | None:
    """The index of the force in ``forces`` ``(N,)`` nearest ``target``; None when it is farther than ``tolerance``."""
    i = int(np.argmin(np.abs(forces - target)))
    return i if abs(forces[i] - target) <= tolerance else None


def _frames_near(forces: np.ndarray, targets: Sequence[float] | None, tolerance: float) -> list[int]:
    """Indices of the ``forces`` ``(N,)`` within ``tolerance`` of one of ``targets`` (every index for ``None``)."""
    if targets is None:
        return list(range(len(forces)))
    near = np.abs(forces[:, None] - np.asarray(targets, dtype=np.float64)[None, :]) <= tolerance
    return np.flatnonzero(near.any(axis=1)).tolist()


def select_pairs(sequence: SequenceInfo, spec: PairSpec) -> list[tuple[int, int]]:
    """Row indices ``(reference, deformed)`` of the pairs ``spec`` picks in one sequence (may be empty)."""
    if spec.frame_gap is not None:
        return [(t + spec.frame_gap, t) for t in range(len(sequence) - spec.frame_gap)]
    forces = sequence.require_forces()
    references = frames_at(forces, spec.reference_force_n, spec.tolerance_n)
    deformed = frames_at(forces, spec.deformed_force_n, spec.tolerance_n)
    if isinstance(spec.reference_force_n, Sequence):  # any two frames once, the lighter one as reference
        return [(r, d) for r in references for d in deformed if forces[d] > forces[r]]
    return [(r, d) for r in references for d in deformed if d != r]


def frames_at(forces: np.ndarray, target: float | Sequence[float], tolerance: float) -> list[int]:
    """Rows of ``forces`` ``(N,)`` a :class:`PairSpec` force picks: every row in a ``[low, high]`` range, or the
    row nearest a single force (none when it is farther than ``tolerance``)."""
    if isinstance(target, Sequence):
        return np.flatnonzero((forces >= target[0]) & (forces <= target[1])).tolist()
    row = nearest_frame(forces, float(target), tolerance)
    return [] if row is None else [row]


def ground_truth_between(sequence: SequenceInfo, r: int, d: int) -> np.ndarray:
    """Ground-truth flow ``(H, W, 2)`` from row ``r`` to row ``d``, from the stored frame-0 flows."""
    flow_r, flow_d = sequence.load_flow(r), sequence.load_flow(d)
    return flow_d if not flow_r.any() else relative_flow(flow_r, flow_d)


def require_sequences(sequences: Sequence[SequenceInfo]) -> None:
    """A dataset needs at least one sequence: a one-line error for none (e.g. an empty split)."""
    if len(sequences) == 0:
        raise ValueError("sequences: expected at least one sequence, got none (an empty split?)")


def check_crop_size(crop_size: int, image_shape: tuple[int, int]) -> None:
    """A square training crop must fit the ``(H, W)`` images."""
    h, w = image_shape
    if not 0 < crop_size <= min(h, w):
        raise ValueError(f"crop_size: expected 1..{min(h, w)} px for {h}x{w} images, got {crop_size}")


def crop_item(item: dict, top: int, left: int, size: int) -> dict:
    """The same ``size``² window of every image-like tensor of a dataset item (last two axes); the rest as is."""
    window = (slice(top, top + size), slice(left, left + size))
    return {k: v[(..., *window)] if torch.is_tensor(v) and v.ndim >= 2 else v for k, v in item.items()}


class ForcePairDataset(Dataset):
    """Registration pairs across sequences, by force (or by frame gap in videos without force: :class:`PairSpec`).

    Each item: ``reference``, ``deformed`` ``(1, H, W)``; ``force_reference``, ``force_deformed``
    (newtons); ``sequence`` (name); when every sequence has them, ``mask_reference``,
    ``mask_deformed`` ``(H, W)`` int64 and ``flow`` ``(2, H, W)`` ground truth reference → deformed;
    with ``feature_radius``, SIFT maps ``features_reference`` / ``features_deformed`` ``(1, H, W)``.
    ``crop_size``: one random square window, the same for every array of an item (training speed;
    RAFT is fully convolutional, so a model trained on crops registers whole images).
    ``extras``: one dict of whole-image tensors per pair (e.g. :func:`usflow.data.teacher.teacher_labels`), added
    to its item before the crop.
    """

    def __init__(
        self,
        sequences: list[SequenceInfo],
        spec: PairSpec,
        *,
        feature_radius: int | None = None,
        crop_size: int | None = None,
        extras: Sequence[dict[str, torch.Tensor]] | None = None,
    ):
        require_sequences(sequences)
        self.sequences = sequences
        self.spec = spec
        self.feature_radius = feature_radius
        self.crop_size = crop_size
        if crop_size is not None:
            check_crop_size(crop_size, sequences[0].load_image(0).shape)
        self.pairs = [(s, r, d) for s, seq in enumerate(sequences) for r, d in select_pairs(seq, spec)]
        if not self.pairs and spec.frame_gap is not None:
            raise ValueError(f"frame_gap={spec.frame_gap}: no sequence of {len(sequences)} has more frames than that")
        if not self.pairs:
            forces = sorted({round(float(f), 1) for seq in sequences for f in seq.force_n})
            raise ValueError(
                f"no pair matches reference {spec.reference_force_n} N / deformed {spec.deformed_force_n} N "
                f"(±{spec.tolerance_n} N) in {len(sequences)} sequence(s); forces present: {forces[:12]}..."
            )
        if extras is not None and len(extras) != len(self.pairs):
            raise ValueError(f"extras: expected one entry per pair ({len(self.pairs)}), got {len(extras)}")
        self.extras = extras
        self.has_masks = all(seq.has_masks for seq in sequences)
        self.has_flow = all(seq.has_flow for seq in sequences)
        self._feature_maps: dict[tuple[int, int], np.ndarray] = {}  # (sequence, row) → bool (H, W)

    def __len__(self) -> int:
        return len(self.pairs)

    def _feature_map(self, s: int, row: int, image: np.ndarray) -> torch.Tensor:
        """SIFT map ``(1, H, W)`` of a frame, computed once (a reference frame serves many pairs)."""
        if (s, row) not in self._feature_maps:
            self._feature_maps[(s, row)] = sift_feature_map(image, radius=self.feature_radius) > 0
        return torch.from_numpy(self._feature_maps[(s, row)].astype(np.float32))[None]

    def __getitem__(self, index: int) -> dict:
        s, r, d = self.pairs[index]
        seq = self.sequences[s]
        item = {
            "reference": torch.from_numpy(seq.load_image(r))[None],
            "deformed": torch.from_numpy(seq.load_image(d))[None],
            "force_reference": _force(seq, r),
            "force_deformed": _force(seq, d),
            "sequence": seq.name,
        }
        if self.feature_radius:
            for key, row in (("reference", r), ("deformed", d)):
                item[f"features_{key}"] = self._feature_map(s, row, item[key][0].numpy())
        if self.has_masks:
            item["mask_reference"] = torch.from_numpy(seq.load_mask(r).astype(np.int64))
            item["mask_deformed"] = torch.from_numpy(seq.load_mask(d).astype(np.int64))
        if self.has_flow:
            item["flow"] = flow_to_torch(ground_truth_between(seq, r, d))
        if self.extras is not None:
            item.update(self.extras[index])
        return self._random_crop(item) if self.crop_size else item

    def _random_crop(self, item: dict) -> dict:
        h, w = item["reference"].shape[-2:]
        top = int(torch.randint(0, h - self.crop_size + 1, ()))
        left = int(torch.randint(0, w - self.crop_size + 1, ()))
        return crop_item(item, top, left, self.crop_size)


class RandomPairSwap(Dataset):
    """``dataset``'s pairs, each presented reversed with probability ``probability`` (the reference registered onto
    the deformed image: decompression as well as compression), so that a network learns both directions.

    A reversed item exchanges every ``*_reference`` / ``*_deformed`` entry and the teacher's labels of the two
    directions (``teacher_*`` / ``teacher_*_swapped``, :func:`usflow.data.teacher.teacher_labels`). The ground-truth
    ``flow`` belongs to one direction, so no item keeps it (the unsupervised losses never read it). Random from
    torch's generator.
    """

    _PAIRED = (("reference", "deformed"), ("force_reference", "force_deformed"), ("mask_reference", "mask_deformed"),
               ("features_reference", "features_deformed"), ("teacher_flow", "teacher_flow_swapped"),
               ("teacher_valid", "teacher_valid_swapped"))

    def __init__(self, dataset: Dataset, probability: float = 0.5):
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"probability: expected a probability in [0, 1], got {probability}")
        self.dataset = dataset
        self.probability = float(probability)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict:
        item = {k: v for k, v in self.dataset[index].items() if k != "flow"}
        if float(torch.rand(())) < self.probability:
            for a, b in self._PAIRED:
                if a in item and b in item:
                    item[a], item[b] = item[b], item[a]
        return item


def _force(seq: SequenceInfo, row: int) -> torch.Tensor:
    """The probe force of a row (NaN for a force-free sequence: pairs by frame gap)."""
    return torch.tensor(float("nan") if seq.force_n is None else seq.force_n[row], dtype=torch.float32)


class ForceSequenceDataset(Dataset):
    """Windows of ``length`` frames in increasing force order, within ``[force_min_n, force_max_n]``.

    Each item: ``images`` ``(T, 1, H, W)``, ``forces`` ``(T,)``, ``sequence`` (name), and when present
    ``flows`` ``(T, 2, H, W)`` (ground truth from the window's first frame) and ``masks`` ``(T, H, W)``.
    """

    def __init__(
        self,
        sequences: list[SequenceInfo],
        *,
        length: int = 10,
        stride: int = 1,
        force_min_n: float = float("-inf"),
        force_max_n: float = float("inf"),
    ):
        if length < 2:
            raise ValueError(f"length: a window needs at least 2 frames, got {length}")
        if stride < 1:
            raise ValueError(f"stride: expected >= 1, got {stride}")
        require_sequences(sequences)
        self.sequences = sequences
        self.length = length
        self.windows: list[tuple[int, np.ndarray]] = []
        for s, seq in enumerate(sequences):
            forces = seq.require_forces()
            rows = np.flatnonzero((forces >= force_min_n) & (forces <= force_max_n))
            rows = rows[np.argsort(forces[rows], kind="stable")]
            for start in range(0, len(rows) - length + 1, stride):
                self.windows.append((s, rows[start : start + length]))
        if not self.windows:
            raise ValueError(
                f"no window of {length} frames with forces in [{force_min_n}, {force_max_n}] N "
                f"in {len(sequences)} sequence(s)"
            )
        self.has_masks = all(seq.has_masks for seq in sequences)
        self.has_flow = all(seq.has_flow for seq in sequences)

    def __len__(self) -> int:
        return len(self.windows)

    def __getitem__(self, index: int) -> dict:
        s, rows = self.windows[index]
        seq = self.sequences[s]
        item = {
            "images": torch.from_numpy(np.stack([seq.load_image(r) for r in rows]))[:, None],
            "forces": torch.from_numpy(seq.force_n[rows].astype(np.float32)),
            "sequence": seq.name,
        }
        if self.has_masks:
            item["masks"] = torch.from_numpy(np.stack([seq.load_mask(r) for r in rows]).astype(np.int64))
        if self.has_flow:
            item["flows"] = torch.stack([flow_to_torch(ground_truth_between(seq, rows[0], r)) for r in rows])
        return item


class SegmentationDataset(Dataset):
    """Every frame that has a mask: ``image`` ``(1, H, W)``, ``mask`` ``(H, W)`` int64, ``force`` (N).

    ``image_size``: resample to this height in px (width in proportion; images by area averaging, masks nearest);
    ``None``: as stored. ``forces``: keep only the frames within ``tolerance_n`` of one of these forces (N), e.g.
    ``[2.0]`` for the 2 N images of paired scans; ``None``: every frame."""

    def __init__(self, sequences: list[SequenceInfo], *, image_size: int | None = None,
                 forces: Sequence[float] | None = None, tolerance_n: float = 1.0):
        require_sequences(sequences)
        missing = [seq.path for seq in sequences if not seq.has_masks]
        if missing:
            raise ValueError(f"{missing[0]}: segmentation needs masks/ in every sequence")
        if image_size is not None and (not isinstance(image_size, int) or image_size < 1):
            raise ValueError(f"image_size: expected a height in px (a positive integer) or None, got {image_size!r}")
        self.sequences = sequences
        self.image_size = image_size
        self.samples = [(s, i) for s, seq in enumerate(sequences) for i in _frames_near(seq.require_forces(), forces, tolerance_n)]
        if forces is not None and not self.samples:
            raise ValueError(f"forces={list(forces)}: none of {len(sequences)} sequence(s) has a frame within "
                             f"{tolerance_n} N of them")

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> dict:
        s, i = self.samples[index]
        seq = self.sequences[s]
        image = torch.from_numpy(seq.load_image(i))[None]
        mask = torch.from_numpy(seq.load_mask(i).astype(np.int64))
        if self.image_size is not None:
            image, mask = resize_images(image[None], self.image_size)[0], resize_masks(mask[None], self.image_size)[0]
        return {
            "image": image,
            "mask": mask,
            "force": torch.tensor(seq.force_n[i], dtype=torch.float32),
            "sequence": seq.name,
        }
