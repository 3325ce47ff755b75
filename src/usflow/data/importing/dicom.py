"""Read one DICOM ultrasound image or cine loop into a :class:`~usflow.data.importing.clip.Clip`.

* Pixels are decoded by pydicom (uncompressed, RLE and the JPEG family through the pylibjpeg plugins, JPEG 2000 where
  Pillow or pylibjpeg-openjpeg can), one frame at a time (:func:`pydicom.pixels.iter_pixels`, which also converts
  YBR_FULL / YBR_FULL_422 to RGB). RGB and PALETTE COLOR (:func:`pydicom.pixels.apply_color_lut`) become their
  luma (ITU-R BT.601, OpenCV's ``RGB2GRAY``); MONOCHROME1 is inverted; monochrome data of more than 8 bits is
  scaled linearly from the clip's own range to 0..255 (logged), colour data of more than 8 bits keeps its top 8.
* Pixel spacing: the B-mode region of the Sequence of Ultrasound Regions (0018,6011) — RegionDataType 1 (tissue),
  the largest by area if several — whose PhysicalDeltaX/Y are in cm (PhysicalUnitsX/YDirection 3, stored ×10 as
  mm); else PixelSpacing (0028,0030: row, column spacing in mm); else unknown.
* Frame times: FrameTime (0018,1063, ms), FrameTimeVector (0018,1065, ms increments, the first 0), CineRate
  (0018,0040) or RecommendedDisplayFrameRate (0008,2144) (frames per second); a single frame is at 0 s.
* Nothing that identifies the patient (names, IDs, dates, institution) is copied into the returned facts.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from itertools import islice
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from .clip import Box, Clip, SaturationTracker

log = logging.getLogger(__name__)

PHOTOMETRIC = ("MONOCHROME1", "MONOCHROME2", "RGB", "YBR_FULL", "YBR_FULL_422", "YBR_RCT", "YBR_ICT", "PALETTE COLOR")
TISSUE = 1  # RegionDataType of a B-mode (tissue) region
IMAGE_DATA_TYPES = (0, 1, 2, 15)  # none, tissue, colour flow, integrated backscatter: the other types are bars/traces
CM = 3  # PhysicalUnitsX/YDirection code of centimetres
EXPECTED_SYNTAXES = ("uncompressed, RLE Lossless or JPEG (baseline, extended, lossless, JPEG-LS; JPEG 2000 with a "
                     "decoder plugin)")


def read_dicom(path: str | Path, *, progress: bool = True) -> Clip:
    """Decode ``path`` (a DICOM image or multi-frame cine loop) into grayscale uint8 frames ``(N, H, W)`` and the
    facts an import needs; a one-line :class:`ValueError` naming the file for anything it cannot read."""
    import pydicom

    path = Path(path)
    ds = _open(path)
    syntax = _transfer_syntax(path, ds)
    photometric = str(ds.get("PhotometricInterpretation", "")).strip()
    if photometric not in PHOTOMETRIC:
        raise ValueError(f"{path}: photometric interpretation {photometric!r} is not supported; "
                         f"expected one of {', '.join(PHOTOMETRIC)}")
    rows, columns = int(ds.Rows), int(ds.Columns)
    n = _number_of_frames(ds)
    to_gray = _converter(path, ds, photometric)  # None: deep monochrome, scaled over the clip once decoded
    tracker = None if photometric.startswith("MONOCHROME") else SaturationTracker()
    decoded = tqdm(islice(_decoded(path, ds), n), total=n, desc=f"decoding {path.name}", unit="frame",
                   disable=not progress)
    frames = [arr if to_gray is None else to_gray(arr, tracker) for arr in decoded]
    if not frames:
        raise ValueError(f"{path}: no frame could be decoded")
    frames = _scaled_monochrome(path, ds, photometric, frames) if to_gray is None else np.stack(frames)
    count = len(frames)
    regions = list(ds.get("SequenceOfUltrasoundRegions", []))
    bmode = _bmode_region(regions)
    spacing, spacing_source = _pixel_spacing(ds, bmode)
    time_s, time_source = _frame_times(path, ds, count)
    facts = {"modality": str(ds.get("Modality", "")) or None}
    manufacturer = str(ds.get("Manufacturer", "")).strip()
    if manufacturer:
        facts["manufacturer"] = manufacturer
    facts.update(transfer_syntax=syntax.name, photometric_interpretation=photometric, n_frames=count)
    if facts["modality"] != "US":
        log.warning("%s: modality %s, not US (ultrasound); imported as it is", path.name, facts["modality"])
    bbox = _clip_box(_box(bmode), rows, columns) if bmode is not None else None
    excluded = [_clip_box(_box(r), rows, columns) for r in regions
                if int(r.get("RegionDataType", 0)) not in IMAGE_DATA_TYPES]
    attributes = {"source": path.name, "format": "dicom",
                  "sop_class": pydicom.uid.UID(str(ds.get("SOPClassUID", ""))).name,
                  "bits_stored": int(ds.get("BitsStored", 8)), "n_ultrasound_regions": len(regions)}
    return Clip(frames=frames, time_s=time_s, time_source=time_source, pixel_spacing_mm=spacing,
                spacing_source=spacing_source, bbox=bbox, exclude_boxes=[b for b in excluded if b is not None],
                saturation=None if tracker is None else tracker.minimum, source_facts=facts, attributes=attributes)


# ------------------------------------------------------------------------------------------- the file


def _open(path: Path):
    import pydicom
    from pydicom.errors import InvalidDicomError

    if not path.is_file():
        raise ValueError(f"src={path}: no such file (expected a DICOM file or a video)")
    try:
        ds = pydicom.dcmread(path)
    except InvalidDicomError:
        raise ValueError(f"{path}: not a DICOM file (no 'DICM' marker at byte 128); expected a DICOM image or cine "
                         "loop") from None
    except Exception as err:  # a truncated or corrupt file: pydicom's reason, in one line
        raise ValueError(f"{path}: not a readable DICOM file ({_first_line(err)})") from None
    if "PixelData" not in ds:
        sop = pydicom.uid.UID(str(ds.get("SOPClassUID", ""))).name or "unknown SOP class"
        raise ValueError(f"{path}: a DICOM file without pixel data ({sop}, modality {ds.get('Modality', '?')}); "
                         "expected an ultrasound image or cine loop")
    for tag in ("Rows", "Columns"):
        if tag not in ds:
            raise ValueError(f"{path}: DICOM image without {tag}; expected an image's Rows and Columns")
    return ds


def _transfer_syntax(path: Path, ds):
    """The file's transfer syntax, if pydicom can decode it here; else a one-line error."""
    from pydicom.pixels import get_decoder

    meta = getattr(ds, "file_meta", None)
    syntax = meta.get("TransferSyntaxUID") if meta is not None else None
    if syntax is None:
        raise ValueError(f"{path}: no transfer syntax in the file meta information; expected a DICOM Part 10 file")
    if not syntax.is_compressed:
        return syntax
    try:
        decoder = get_decoder(syntax)
    except NotImplementedError:
        raise ValueError(f"{path}: transfer syntax {syntax.name} ({syntax}) is not supported; expected "
                         f"{EXPECTED_SYNTAXES}") from None
    if not decoder.is_available:
        missing = "; ".join(str(m) for m in getattr(decoder, "missing_dependencies", []))  # e.g. "pylibjpeg - requires ..."
        raise ValueError(f"{path}: transfer syntax {syntax.name} ({syntax}) is not supported by the installed decoders"
                         f"{' (' + missing + ')' if missing else ''}; expected {EXPECTED_SYNTAXES}")
    return syntax


def _number_of_frames(ds) -> int:
    try:
        return max(1, int(ds.get("NumberOfFrames", 1) or 1))
    except (TypeError, ValueError):
        return 1


def _decoded(path: Path, ds) -> Iterator[np.ndarray]:
    """pydicom's frames one at a time (YBR converted to RGB), with any decoding error as one line naming the file."""
    from pydicom.pixels import iter_pixels

    try:
        yield from iter_pixels(ds)
    except Exception as err:  # corrupt or truncated pixel data: one line, not pydicom's traceback
        raise ValueError(f"{path}: its pixel data could not be decoded ({_first_line(err)})") from None


def _first_line(err: Exception) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


# ------------------------------------------------------------------------------------------- pixels


def _converter(path: Path, ds, photometric: str):
    """A function ``(decoded frame, saturation tracker) -> uint8 (H, W)`` for this file's pixel format; ``None`` for
    monochrome data of more than 8 bits or signed, which :func:`_scaled_monochrome` scales over the whole clip."""
    from pydicom.pixels import apply_color_lut

    bits = int(ds.get("BitsStored", 8))
    if photometric == "PALETTE COLOR":
        def colours(arr):
            try:
                return apply_color_lut(arr, ds)
            except Exception as err:
                raise ValueError(f"{path}: its palette colour lookup table could not be applied "
                                 f"({_first_line(err)})") from None

        indices = np.arange(2 ** min(int(ds.get("BitsAllocated", 8)), 16), dtype=np.uint16 if bits > 8 else np.uint8)
        shift = 8 if int(colours(indices).max()) > 255 else 0  # 16-bit colour entries (some files store 8-bit ones)
        if bits > 8 or shift:
            log.info("%s: %d-bit palette indices, %d-bit palette colours%s", path.name, bits, 16 if shift else 8,
                     " (their top 8 bits kept)" if shift else "")
        return lambda arr, tracker: _rgb(colours(arr) >> shift if shift else colours(arr), tracker)
    if photometric.startswith("MONOCHROME"):
        invert = photometric == "MONOCHROME1"
        signed = int(ds.get("PixelRepresentation", 0)) == 1
        if bits <= 8 and not signed:
            return lambda arr, tracker: 255 - arr.astype(np.uint8) if invert else arr.astype(np.uint8)
        return None  # _scaled_monochrome, once every frame is decoded
    shift = max(bits - 8, 0)
    if shift:
        log.info("%s: %d-bit colour data: its top 8 bits kept", path.name, bits)
    return lambda arr, tracker: _rgb((arr >> shift) if shift else arr, tracker)


def _rgb(rgb: np.ndarray, tracker: SaturationTracker | None) -> np.ndarray:
    """Luma uint8 ``(H, W)`` of ``rgb`` ``(H, W, 3)`` (values 0..255), recording its saturation."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if tracker is not None:
        tracker.update(rgb)
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def _scaled_monochrome(path: Path, ds, photometric: str, raw: list[np.ndarray]) -> np.ndarray:
    """Monochrome frames of more than 8 bits (or signed) ``(H, W)`` each → uint8 ``(N, H, W)``, scaled linearly from
    the clip's own range to 0..255 (MONOCHROME1 inverted)."""
    low, high = min(float(f.min()) for f in raw), max(float(f.max()) for f in raw)
    signed = int(ds.get("PixelRepresentation", 0)) == 1
    log.info("%s: %d-bit %s data scaled linearly from its range [%g, %g] to 0..255", path.name,
             int(ds.get("BitsStored", 8)), "signed" if signed else "unsigned", low, high)
    scale = 255.0 / max(high - low, 1)
    frames = np.stack([np.clip(np.rint((f.astype(np.float64) - low) * scale), 0, 255).astype(np.uint8) for f in raw])
    return 255 - frames if photometric == "MONOCHROME1" else frames


# ------------------------------------------------------------------------------------------- geometry and time


def _bmode_region(regions: list):
    """The B-mode region: RegionDataType 1 (tissue), the largest by area (the first of equal ones); ``None`` if none."""
    tissue = [(r, box) for r in regions if int(r.get("RegionDataType", 0)) == TISSUE and (box := _box(r)) is not None]
    return max(tissue, key=lambda region_box: _area(region_box[1]))[0] if tissue else None


def _area(box: Box) -> int:
    x0, y0, x1, y1 = box
    return (x1 - x0 + 1) * (y1 - y0 + 1)


def _box(region) -> Box | None:
    try:
        return tuple(int(region.get(k)) for k in ("RegionLocationMinX0", "RegionLocationMinY0", "RegionLocationMaxX1",
                                                  "RegionLocationMaxY1"))
    except (TypeError, ValueError):  # a keyword missing (None) or not a number
        return None


def _clip_box(box: Box | None, rows: int, columns: int) -> Box | None:
    """``box`` within the frame (scanners write MaxX1 = Columns at times); ``None`` when nothing of it is inside."""
    if box is None:
        return None
    x0, y0, x1, y1 = max(box[0], 0), max(box[1], 0), min(box[2], columns - 1), min(box[3], rows - 1)
    return (x0, y0, x1, y1) if x0 <= x1 and y0 <= y1 else None


def _pixel_spacing(ds, bmode) -> tuple[tuple[float, float] | None, str]:
    """``((x, y) mm, source)``: the B-mode region's physical deltas (cm → mm), else PixelSpacing, else unknown."""
    if bmode is not None:
        units = (int(bmode.get("PhysicalUnitsXDirection", 0)), int(bmode.get("PhysicalUnitsYDirection", 0)))
        deltas = (float(bmode.get("PhysicalDeltaX", 0) or 0), float(bmode.get("PhysicalDeltaY", 0) or 0))
        if units == (CM, CM) and min(deltas) > 0:
            return (10.0 * deltas[0], 10.0 * deltas[1]), "ultrasound_region"
    spacing = ds.get("PixelSpacing")
    if spacing is not None and len(spacing) == 2 and min(float(v) for v in spacing) > 0:
        return (float(spacing[1]), float(spacing[0])), "PixelSpacing"  # (row spacing = y, column spacing = x)
    return None, "unknown"


def _frame_times(path: Path, ds, n: int) -> tuple[np.ndarray | None, str]:
    """``((N,) seconds from the first frame, source)``, or ``(None, "unknown")`` when the file gives no frame time."""
    if n == 1:
        return np.zeros(1), "single_frame"
    frame_time = _positive(ds.get("FrameTime"))
    if frame_time:
        return np.arange(n) * frame_time / 1000.0, "FrameTime"
    vector = ds.get("FrameTimeVector")
    if vector is not None and len(vector) > 0:
        increments = np.asarray([float(v) for v in vector], np.float64)
        if len(increments) != n or np.any(increments[1:] <= 0):
            raise ValueError(f"{path}: FrameTimeVector has {len(increments)} increments for {n} frames; expected one "
                             "positive increment (ms) per frame after the first (0)")
        return np.cumsum(increments) / 1000.0 - increments[0] / 1000.0, "FrameTimeVector"
    for keyword in ("CineRate", "RecommendedDisplayFrameRate"):
        rate = _positive(ds.get(keyword))
        if rate:
            return np.arange(n) / rate, keyword
    return None, "unknown"


def _positive(value) -> float | None:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) and value > 0 else None
