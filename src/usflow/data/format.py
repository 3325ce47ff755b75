"""The usflow dataset format on disk: write, read and validate.

Layout (documented for users in ``data/README.md``)::

    <root>/dataset.json                      image size, pixel spacing, sequence kind, generator and seed
    <root>/<split>/<sequence>/meta.csv       frame,force_n[,time_s,probe_x_mm] (force-free kinds: frame,time_s)
    <root>/<split>/<sequence>/frames/000000.png   8-bit grayscale B-mode (RGB(A) and 16-bit grayscale are read too:
                                                  converted to grayscale in [0, 1], logged once per sequence)
    <root>/<split>/<sequence>/masks/000000.png    optional, 0 background / 1 vein / 2 artery
    <root>/<split>/<sequence>/flow/000000.npy     optional, float32 (H, W, 2), frame 0 → this frame
    <root>/<split>/<sequence>/needle.csv          optional, frame,tip_x,tip_y
    <root>/<split>/<sequence>/shaft.csv           optional, frame,x,y: the needle shaft, entry → tip, per frame
    <root>/<split>/<sequence>/sequence.json       optional, a JSON object of facts about the sequence
                                                  (e.g. "rate_bpm" of a respiratory clip, "curvature" of a needle)
    <root>/<split>/<sequence>/region.png          optional, uint8 0/255 (H, W): the imaging region (255 = B-mode
                                                  pixels, 0 = background, burned-in annotations, colour bars)

Reading validates everything up front; any problem raises :class:`DatasetFormatError` with one line
naming the file and what was expected (PNGs are checked without decoding their pixels). Loading a frame, mask or
flow checks that file again: a file truncated or rewritten since, or a mask holding labels other than
:data:`MASK_LABELS`, is the same kind of one-line error, never a decoder's message without a file name.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import shutil
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

FORMAT_VERSION = 1
REQUIRED_COLUMNS = ("frame", "force_n")
OPTIONAL_COLUMNS = ("time_s", "probe_x_mm")
# Sequence kinds (dataset.json "kind"). Force-indexed kinds need force_n in meta.csv; force-free kinds
# (video with no probe force) need time_s instead. A dataset without "kind" is force-indexed.
FORCE_INDEXED_KINDS = ("palpation", "scanning", "scanning_paired")
FORCE_FREE_KINDS = ("respiratory", "needle", "clip")  # clip: an imported scan without a force log
SPLITS = ("train", "val", "test")
MASK_LABELS = {0: "background", 1: "vein", 2: "artery"}
# PNG modes a frame may have (Pillow's names) → what a message calls them. Colour frames are read as their BT.601 luma,
# 16-bit ones scaled from 0..65535 (SequenceInfo.load_image). Masks and region.png are 8-bit grayscale only.
FRAME_MODES = {"L": "8-bit grayscale", "RGB": "RGB colour", "RGBA": "RGBA colour", "I;16": "16-bit grayscale",
               "I;16B": "16-bit grayscale", "I": "16-bit grayscale"}
GRAYSCALE = {"L": "8-bit grayscale"}  # masks and region.png

log = logging.getLogger(__name__)


class DatasetFormatError(ValueError):
    """A dataset on disk does not follow the usflow format; the message names the file."""


@dataclass(frozen=True)
class DatasetInfo:
    """Contents of ``dataset.json``."""

    image_size: tuple[int, int]  # (H, W)
    pixel_spacing_mm: float
    generator: dict | None = None  # {"name", "kind", "seed", ...} when synthetic
    kind: str | None = None  # a FORCE_INDEXED_KINDS or FORCE_FREE_KINDS entry; None: force-indexed

    @property
    def has_forces(self) -> bool:
        """Whether the sequences are indexed by probe force (``force_n`` in every meta.csv)."""
        return self.kind not in FORCE_FREE_KINDS

    def to_json(self) -> dict:
        out = {
            "format_version": FORMAT_VERSION,
            "image_size": list(self.image_size),
            "pixel_spacing_mm": self.pixel_spacing_mm,
            "generator": self.generator,
        }
        if self.kind is not None:
            out["kind"] = self.kind
        return out


@dataclass(frozen=True)
class SequenceInfo:
    """One validated sequence folder: its frame table and which optional parts it has."""

    path: Path
    split: str
    frames: np.ndarray  # (N,) int frame indices, in file order
    force_n: np.ndarray | None  # (N,) float newtons; None for a force-free kind
    time_s: np.ndarray | None = None  # (N,)
    probe_x_mm: np.ndarray | None = None  # (N,)
    has_masks: bool = False
    has_flow: bool = False
    has_region: bool = False  # region.png: the imaging region, one mask for every frame
    needle_tips: np.ndarray | None = field(default=None, repr=False)  # (N, 2) x, y pixels; NaN where absent
    needle_shafts: list[np.ndarray] | None = field(default=None, repr=False)  # N arrays (K, 2) x, y px; (0, 2) where absent
    attributes: dict = field(default_factory=dict)  # sequence.json
    image_size: tuple[int, int] | None = None  # (H, W) of dataset.json, which every file is checked against on loading

    @property
    def name(self) -> str:
        return self.path.name

    def __len__(self) -> int:
        return len(self.frames)

    def frame_path(self, i: int) -> Path:
        return self.path / "frames" / f"{int(self.frames[i]):06d}.png"

    def mask_path(self, i: int) -> Path:
        return self.path / "masks" / f"{int(self.frames[i]):06d}.png"

    def flow_path(self, i: int) -> Path:
        return self.path / "flow" / f"{int(self.frames[i]):06d}.npy"

    @property
    def region_path(self) -> Path:
        return self.path / "region.png"

    def load_region(self) -> np.ndarray:
        """The imaging region, bool ``(H, W)`` (True on B-mode pixels); a one-line error when the sequence has none."""
        if not self.has_region:
            raise DatasetFormatError(f"{self.region_path}: missing (this sequence has no imaging-region mask)")
        return np.asarray(_open_png(self.region_path, self.image_size, GRAYSCALE, decode=True), dtype=np.uint8) > 0

    def load_image(self, i: int) -> np.ndarray:
        """Frame ``i`` (row index into the table) as float32 ``(H, W)`` in [0, 1]: an 8-bit frame / 255, an RGB(A)
        frame its BT.601 luma / 255, a 16-bit frame / 65535 (:data:`FRAME_MODES`; reading logs the conversion)."""
        image = _open_png(self.frame_path(i), self.image_size, FRAME_MODES, decode=True)
        if image.mode in ("RGB", "RGBA"):
            image = image.convert("L")  # ITU-R BT.601 luma
        return np.asarray(image, dtype=np.float32) / (255.0 if image.mode == "L" else 65535.0)

    def load_mask(self, i: int) -> np.ndarray:
        """Mask ``i`` as uint8 ``(H, W)`` with labels 0/1/2 (:data:`MASK_LABELS`)."""
        return _read_mask(self.mask_path(i), self.image_size)

    def require_forces(self) -> np.ndarray:
        """``force_n`` ``(N,)``; a one-line error naming the sequence when it has none (a force-free kind)."""
        if self.force_n is None:
            raise DatasetFormatError(f"{self.path / 'meta.csv'}: has no force_n (a force-free sequence kind); "
                                     f"force-indexed data needs a {' or '.join(FORCE_INDEXED_KINDS)} dataset")
        return self.force_n

    def load_flow(self, i: int) -> np.ndarray:
        """Ground-truth flow from frame 0 to frame ``i``, float32 ``(H, W, 2)``; NaN where it is undefined."""
        return _read_flow(self.flow_path(i), self.image_size)


@dataclass(frozen=True)
class UltrasoundDataset:
    """A validated dataset: its info and its sequences by split."""

    root: Path
    info: DatasetInfo
    sequences: dict[str, list[SequenceInfo]]

    def split(self, name: str) -> list[SequenceInfo]:
        """The sequences of split ``name``; a one-line error naming the dataset when it has none (no ``<name>/``
        folder, or one without a sequence folder: reading leaves empty splits out)."""
        if name not in self.sequences:
            raise DatasetFormatError(
                f"{self.root}: no split {name!r}: expected a folder {name}/ holding at least one <sequence>/ folder, "
                f"found split(s): {', '.join(sorted(self.sequences)) or 'none'}"
            )
        return self.sequences[name]


# ----------------------------------------------------------------------------------------- writing


def require_new_folder(out_dir: Path) -> None:
    """A one-line :class:`FileExistsError` when ``out_dir`` exists and is not an empty folder: nothing a user wrote
    is ever written over."""
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise FileExistsError(f"out_dir={out_dir}: exists and is not empty; choose a new folder (nothing was written)")


@contextmanager
def new_dataset_folder(out_dir: str | Path) -> Iterator[Path]:
    """Write a dataset atomically: the block writes into the yielded ``<out_dir>.partial``, renamed to ``out_dir``
    when the block completes and removed when it fails or is interrupted, so no half dataset ever looks whole.
    ``out_dir`` must not exist or be empty (:func:`require_new_folder`)."""
    out_dir = Path(out_dir)
    require_new_folder(out_dir)
    partial = out_dir.with_name(out_dir.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)  # left by a process that was killed
    try:
        yield partial
        if out_dir.exists():
            out_dir.rmdir()  # empty, checked above
        partial.rename(out_dir)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise


def write_dataset_info(root: Path, info: DatasetInfo) -> None:
    root.mkdir(parents=True, exist_ok=True)
    (root / "dataset.json").write_text(json.dumps(info.to_json(), indent=2) + "\n")


def write_sequence(
    seq_dir: Path,
    images: list[np.ndarray],
    force_n: list[float],
    *,
    time_s: list[float] | None = None,
    probe_x_mm: list[float] | None = None,
    masks: list[np.ndarray] | None = None,
    flows: list[np.ndarray] | None = None,
    needle_tips: np.ndarray | None = None,
    needle_shafts: list[np.ndarray] | None = None,
    attributes: dict | None = None,
    region: np.ndarray | None = None,
) -> None:
    """Write one sequence folder. ``images``/``masks``: uint8 ``(H, W)``; ``flows``: ``(H, W, 2)`` (NaN where
    undefined); ``force_n``: ``None`` for a force-free kind (then give ``time_s``); ``needle_tips``: ``(N, 2)``
    x, y px (NaN rows are left out of needle.csv); ``needle_shafts``: N arrays ``(K, 2)`` x, y px; ``attributes``:
    sequence.json (JSON-serialisable facts about the sequence); ``region``: the imaging region ``(H, W)`` (bool or
    non-zero inside), written as region.png (0/255)."""
    if seq_dir.exists() and any(seq_dir.iterdir()):
        raise FileExistsError(f"{seq_dir}: already exists and is not empty; refusing to overwrite it")
    (seq_dir / "frames").mkdir(parents=True, exist_ok=True)
    columns = {"frame": list(range(len(images)))}
    if force_n is not None:
        columns["force_n"] = force_n
    if time_s is not None:
        columns["time_s"] = time_s
    if probe_x_mm is not None:
        columns["probe_x_mm"] = probe_x_mm
    _write_csv(seq_dir / "meta.csv", list(columns), zip(*columns.values()))
    if needle_tips is not None:
        tips = np.asarray(needle_tips, np.float64)
        _write_csv(seq_dir / "needle.csv", ["frame", "tip_x", "tip_y"],
                   ((i, float(x), float(y)) for i, (x, y) in enumerate(tips) if np.isfinite([x, y]).all()))
    if attributes is not None:
        (seq_dir / "sequence.json").write_text(json.dumps(attributes, indent=2) + "\n")
    if region is not None:
        Image.fromarray(np.where(np.asarray(region) > 0, 255, 0).astype(np.uint8)).save(seq_dir / "region.png")
    if needle_shafts is not None:
        _write_csv(seq_dir / "shaft.csv", ["frame", "x", "y"],
                   ((i, float(x), float(y)) for i, shaft in enumerate(needle_shafts) for x, y in np.asarray(shaft)))
    for i, image in enumerate(images):
        Image.fromarray(np.asarray(image, np.uint8)).save(seq_dir / "frames" / f"{i:06d}.png")
    if masks is not None:
        (seq_dir / "masks").mkdir(exist_ok=True)
        for i, mask in enumerate(masks):
            Image.fromarray(np.asarray(mask, np.uint8)).save(seq_dir / "masks" / f"{i:06d}.png")
    if flows is not None:
        (seq_dir / "flow").mkdir(exist_ok=True)
        for i, flow in enumerate(flows):
            np.save(seq_dir / "flow" / f"{i:06d}.npy", np.asarray(flow, np.float32))


def _write_csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])


# ----------------------------------------------------------------------------------------- reading


def read_dataset(root: str | Path) -> UltrasoundDataset:
    """Read and validate a dataset folder; raise :class:`DatasetFormatError` naming the first problem."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetFormatError(f"{root}: dataset folder does not exist")
    info = _read_info(root / "dataset.json")
    sequences: dict[str, list[SequenceInfo]] = {}
    for split_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        seq_dirs = sorted(p for p in split_dir.iterdir() if p.is_dir())
        if seq_dirs:
            sequences[split_dir.name] = [_read_sequence(d, split_dir.name, info) for d in seq_dirs]
    if not sequences:
        raise DatasetFormatError(f"{root}: no <split>/<sequence>/ folders found")
    return UltrasoundDataset(root=root, info=info, sequences=sequences)


def read_dataset_info(root: str | Path) -> DatasetInfo:
    """Read and validate ``<root>/dataset.json`` alone (no sequences)."""
    return _read_info(Path(root) / "dataset.json")


def _read_info(path: Path) -> DatasetInfo:
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (expected image_size and pixel_spacing_mm)")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise DatasetFormatError(f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    size = raw.get("image_size") if isinstance(raw, dict) else None
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(s, int) and s > 0 for s in size)):
        raise DatasetFormatError(f"{path}: 'image_size' must be [H, W] positive integers, got {size!r}")
    spacing = raw.get("pixel_spacing_mm")
    if not isinstance(spacing, (int, float)) or not spacing > 0:
        raise DatasetFormatError(f"{path}: 'pixel_spacing_mm' must be a positive number, got {spacing!r}")
    kind = raw.get("kind")
    if kind is not None and kind not in FORCE_INDEXED_KINDS + FORCE_FREE_KINDS:
        raise DatasetFormatError(f"{path}: 'kind' must be one of {', '.join(FORCE_INDEXED_KINDS + FORCE_FREE_KINDS)} "
                                 f"(or absent: force-indexed), got {kind!r}")
    return DatasetInfo(image_size=(size[0], size[1]), pixel_spacing_mm=float(spacing), generator=raw.get("generator"),
                       kind=kind)


def _read_sequence(seq_dir: Path, split: str, info: DatasetInfo) -> SequenceInfo:
    columns = _read_meta(seq_dir / "meta.csv", ("frame", "force_n") if info.has_forces else ("frame", "time_s"))
    frames = columns["frame"].astype(int)
    if np.any(frames != columns["frame"]) or np.any(frames < 0) or len(set(frames)) != len(frames):
        raise DatasetFormatError(f"{seq_dir / 'meta.csv'}: 'frame' must be distinct non-negative integers")
    seq = SequenceInfo(
        path=seq_dir,
        split=split,
        frames=frames,
        force_n=columns.get("force_n"),
        time_s=columns.get("time_s"),
        probe_x_mm=columns.get("probe_x_mm"),
        has_masks=(seq_dir / "masks").is_dir(),
        has_flow=(seq_dir / "flow").is_dir(),
        has_region=(seq_dir / "region.png").exists(),
        needle_tips=_read_needle(seq_dir / "needle.csv", frames, info.image_size),
        needle_shafts=_read_shafts(seq_dir / "shaft.csv", frames),
        attributes=_read_attributes(seq_dir / "sequence.json"),
        image_size=info.image_size,
    )
    size, rows = info.image_size, range(len(seq))
    if seq.has_region:
        _check_region(seq.region_path, size)
    modes = Counter(_open_png(seq.frame_path(i), size, FRAME_MODES, decode=False).mode for i in rows)
    _check_listed(seq_dir / "frames", [seq.frame_path(i) for i in rows])
    if seq.has_masks:  # their labels are checked when each is loaded (decoding every mask here would triple the time)
        for i in rows:
            _open_png(seq.mask_path(i), size, GRAYSCALE, decode=False)
        _check_listed(seq_dir / "masks", [seq.mask_path(i) for i in rows])
    if seq.has_flow:
        for i in rows:
            _read_flow(seq.flow_path(i), size, header_only=True)
        _check_listed(seq_dir / "flow", [seq.flow_path(i) for i in rows])
    converted = {mode: n for mode, n in modes.items() if mode != "L"}
    if converted:
        log.info("%s: %s; read as grayscale in [0, 1] (colour: BT.601 luma; 16-bit: / 65535)", seq_dir / "frames",
                 ", ".join(f"{n} {FRAME_MODES[mode]} frame(s)" for mode, n in sorted(converted.items())))
    return seq


def _read_meta(path: Path, required: tuple[str, ...] = REQUIRED_COLUMNS) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (expected columns {', '.join(required)})")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
        header = rows[0].keys() if rows else []
    missing = [c for c in required if c not in header]
    if missing:
        raise DatasetFormatError(f"{path}: missing column(s) {', '.join(missing)} (or no rows)")
    out = {}
    for col in dict.fromkeys(REQUIRED_COLUMNS + OPTIONAL_COLUMNS):
        if col not in header:
            continue
        values = []
        for line, row in enumerate(rows, start=2):
            try:
                v = float(row[col])
            except (TypeError, ValueError):
                raise DatasetFormatError(f"{path}: line {line}: {col}={row[col]!r} is not a number") from None
            if not math.isfinite(v):
                raise DatasetFormatError(f"{path}: line {line}: {col}={row[col]!r} is not finite")
            if col == "force_n" and v < 0:  # the pressing force along the probe's axis (data/README.md)
                raise DatasetFormatError(f"{path}: line {line}: force_n: expected a pressing force >= 0 N, got {v:g}")
            values.append(v)
        out[col] = np.asarray(values, dtype=np.float64)
    return out


def _read_needle(path: Path, frames: np.ndarray, size: tuple[int, int]) -> np.ndarray | None:
    """needle.csv's tips ``(N, 2)`` by meta.csv row, NaN for frames it does not list (sparse tips)."""
    if not path.is_file():
        return None
    tips = np.full((len(frames), 2), np.nan)
    h, w = size
    for line, frame, (x, y) in _frame_points(path, ("tip_x", "tip_y"), frames):
        if not (-0.5 <= x <= w - 0.5 and -0.5 <= y <= h - 0.5):
            raise DatasetFormatError(f"{path}: line {line}: tip ({x:g}, {y:g}) is outside the {h}x{w} image")
        tips[frame] = (x, y)
    return tips


def _read_shafts(path: Path, frames: np.ndarray) -> list[np.ndarray] | None:
    """shaft.csv's polylines by meta.csv row (file order within a frame), ``(0, 2)`` for frames it does not list."""
    if not path.is_file():
        return None
    points: list[list[tuple[float, float]]] = [[] for _ in frames]
    for _, frame, point in _frame_points(path, ("x", "y"), frames):
        points[frame].append(point)
    return [np.asarray(p, np.float64).reshape(-1, 2) for p in points]


def _read_attributes(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise DatasetFormatError(f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    if not isinstance(raw, dict):
        raise DatasetFormatError(f"{path}: expected a JSON object, got {type(raw).__name__}")
    return raw


def _frame_points(path: Path, columns: tuple[str, str], frames: np.ndarray):
    """``(line, meta.csv row, (x, y))`` of every row of a ``frame,<x>,<y>`` csv, validated."""
    index = {int(f): i for i, f in enumerate(frames)}
    with open(path, newline="") as fh:
        for line, row in enumerate(csv.DictReader(fh), start=2):
            try:
                frame, x, y = int(row["frame"]), float(row[columns[0]]), float(row[columns[1]])
            except (KeyError, TypeError, ValueError):
                raise DatasetFormatError(f"{path}: line {line}: expected numeric frame,{','.join(columns)}") from None
            if not (math.isfinite(x) and math.isfinite(y)):
                raise DatasetFormatError(f"{path}: line {line}: ({x}, {y}) is not finite; leave frames without one out")
            if frame not in index:
                raise DatasetFormatError(f"{path}: line {line}: frame {frame} is not in meta.csv")
            yield line, index[frame], (x, y)


def _open_png(path: Path, size: tuple[int, int] | None, modes: dict[str, str], *, decode: bool) -> Image.Image:
    """The image at ``path``, checked: present, a complete image file, one of ``modes`` (Pillow mode → what it is), of
    ``size`` ``(H, W)`` (``None``: any). ``decode``: decode its pixels (the image returned holds them); else verify the
    file's checksums only, without decoding (fast: validation of a whole dataset), and return it unusable but for
    its ``mode`` and ``size``. Anything else is a one-line :class:`DatasetFormatError` naming the file."""
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (listed in meta.csv)")
    try:
        with Image.open(path) as image:
            if decode:
                image.load()
            else:
                image.verify()
    except (OSError, SyntaxError, ValueError) as err:  # Pillow: unidentified, truncated or corrupt (bad checksum)
        if isinstance(err, UnidentifiedImageError):
            got = "a file that is not an image"
        else:
            got = f"a truncated or corrupt one ({(str(err).splitlines() or [type(err).__name__])[0]})"
        raise DatasetFormatError(f"{path}: expected a complete PNG image, got {got}") from None
    if image.mode not in modes:
        kinds = list(dict.fromkeys(modes.values()))
        raise DatasetFormatError(f"{path}: expected {', '.join(kinds[:-1]) + ' or ' if len(kinds) > 1 else ''}{kinds[-1]} "
                                 f"(PNG mode {', '.join(map(repr, modes))}), got mode {image.mode!r}")
    w, h = image.size
    if size is not None and (h, w) != tuple(size):
        raise DatasetFormatError(f"{path}: image is {h}x{w}, dataset.json says {size[0]}x{size[1]}")
    return image


def _read_mask(path: Path, size: tuple[int, int] | None) -> np.ndarray:
    """A mask PNG as uint8 ``(H, W)``: checked as :func:`_open_png` does, and holding only :data:`MASK_LABELS`."""
    mask = np.asarray(_open_png(path, size, GRAYSCALE, decode=True), dtype=np.uint8)
    if mask.max(initial=0) > max(MASK_LABELS):
        found = np.unique(mask)
        unknown = found[~np.isin(found, list(MASK_LABELS))]
        raise DatasetFormatError(
            f"{path}: expected mask labels {', '.join(f'{k} ({v})' for k, v in MASK_LABELS.items())}, got "
            f"{', '.join(str(v) for v in unknown[:6])}{' ...' if len(unknown) > 6 else ''}")
    return mask


def _check_listed(folder: Path, listed: list[Path]) -> None:
    """Every file of ``folder`` with the suffix of ``listed`` is one of them (one per meta.csv row): a frame count in
    meta.csv that disagrees with the files is a one-line error naming the folder."""
    names = {p.name for p in listed}
    extra = sorted(p.name for p in folder.glob(f"*{listed[0].suffix}") if p.name not in names) if listed else []
    if extra:
        raise DatasetFormatError(
            f"{folder}: expected one file per meta.csv row ({len(names)}), got {len(extra)} more not listed there "
            f"(e.g. {extra[0]}); list every frame in meta.csv or remove the file(s)")


def _check_region(path: Path, size: tuple[int, int]) -> None:
    """region.png: an 8-bit grayscale PNG of the frames' size holding only 0 and 255."""
    values = np.unique(np.asarray(_open_png(path, size, GRAYSCALE, decode=True)))
    if not set(values.tolist()) <= {0, 255}:
        raise DatasetFormatError(f"{path}: an imaging-region mask holds only 0 (outside) and 255 (inside), "
                                 f"found {', '.join(str(v) for v in values[:6])}")


def _read_flow(path: Path, size: tuple[int, int] | None, *, header_only: bool = False) -> np.ndarray:
    """A flow file as float32 ``(H, W, 2)`` of the frames' ``size`` (``None``: any); ``header_only``: memory-mapped,
    its data not read (validation). Anything else is a one-line :class:`DatasetFormatError` naming the file."""
    expected = f"float32 {(*size, 2) if size is not None else '(H, W, 2)'}"
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (flow/ exists, so every frame needs one)")
    try:
        arr = np.load(path, mmap_mode="r" if header_only else None)
    except (OSError, ValueError, EOFError):
        raise DatasetFormatError(f"{path}: expected a .npy file of {expected}, got a truncated or unreadable one") from None
    shape_ok = arr.shape == (*size, 2) if size is not None else (arr.ndim == 3 and arr.shape[-1] == 2)
    if not shape_ok or arr.dtype != np.float32:
        raise DatasetFormatError(f"{path}: expected {expected}, got {arr.dtype} {arr.shape}")
    return arr
