"""One scanner file → one usflow dataset: read (DICOM or video), align a force log, find the imaging region, write.

:func:`import_scan` is what ``python import.py`` runs (:mod:`usflow.cli.importing`)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from usflow.data.format import require_new_folder

from .clip import Clip
from .dicom import read_dicom
from .force_log import align_forces, read_force_log
from .region import imaging_region
from .video import VIDEO_SUFFIXES, read_video
from .writer import write_clip

log = logging.getLogger(__name__)

GENERATOR_NAME = "usflow.import"
FORMATS = ("auto", "dicom", "video")
UNKNOWN_SPACING_MM = 1.0  # dataset.json's placeholder when no spacing is known (generator.pixel_spacing_source: unknown)


def import_scan(src: str | Path, out_dir: str | Path, *, split: str = "test", name: str | None = None,
                format: str = "auto", force_log: str | Path | None = None, force_clock_offset_s: float = 0.0,
                force_log_outside: str = "error", pixel_spacing_mm: float | None = None,
                frame_rate_hz: float | None = None, blank_outside_region: bool = False, region_options: dict | None = None,
                progress: bool = True) -> Path:
    """Import ``src`` (a DICOM image / cine loop or a video) as the dataset ``out_dir``; return ``out_dir``.

    Args:
        split, name: where the one sequence goes (``name``: the file's stem by default).
        format: ``"auto"`` (a video by its suffix, else DICOM), ``"dicom"`` or ``"video"``.
        force_log: a CSV ``time_s,force_n``; with it the dataset is a ``palpation`` (``force_n`` per frame), without
            it a force-free ``clip``.
        force_clock_offset_s: added to the log's times to put them on the frames' clock (from the first frame, s).
        force_log_outside: ``"error"`` or ``"drop"``: what to do with frames outside the log's time span.
        pixel_spacing_mm: overrides the file's spacing (a video has none).
        frame_rate_hz: overrides the file's frame timing.
        blank_outside_region: set every pixel outside the imaging region to 0 (removes burned-in text, which may
            name the patient, from the frames).
        region_options: keywords of :func:`usflow.data.importing.region.imaging_region` (its thresholds).

    Every user mistake is one line naming the file or argument: :class:`ValueError` or :class:`FileExistsError`.
    """
    src, out_dir = Path(src), Path(out_dir)
    require_new_folder(out_dir)  # before anything is decoded (the writer checks again)
    for label, value in (("pixel_spacing_mm", pixel_spacing_mm), ("frame_rate_hz", frame_rate_hz)):
        if value is not None and not (np.isfinite(float(value)) and float(value) > 0):
            raise ValueError(f"{label}={value!r}: expected a positive number (or null: from the file)")
    log_data = read_force_log(force_log) if force_log is not None else None  # a bad log fails before decoding
    clip = read_clip(src, format=format, progress=progress)

    spacing_mm, spacing_source, spacing_xy = _spacing(src, clip, pixel_spacing_mm)
    time_s, time_source = _times(src, clip, frame_rate_hz, needed=log_data is not None)
    mask = imaging_region(clip.frames, bbox=clip.bbox, exclude_boxes=clip.exclude_boxes, saturation=clip.saturation,
                          **(region_options or {}))
    attributes = {**clip.attributes, "frame_time_source": time_source,
                  "frame_time_s": _uniform_step(time_s), "pixel_spacing_xy_mm": spacing_xy,
                  "region_source": "ultrasound_region" if clip.bbox is not None else "frame",
                  "region_bbox_xyxy": list(clip.bbox) if clip.bbox is not None else None,
                  "region_fraction": round(float(mask.mean()), 4)}
    frames, force_n = clip.frames, None
    if log_data is not None:
        keep, force_n = align_forces(time_s, log_data, clock_offset_s=force_clock_offset_s, outside=force_log_outside)
        kept = np.flatnonzero(keep)
        attributes.update(force_log=log_data.path.name, force_clock_offset_s=float(force_clock_offset_s),
                          source_frames=[int(kept[0]), int(kept[-1])], n_frames_dropped=int(len(keep) - len(kept)))
        if len(kept) < len(keep):
            log.warning("%s: %d of %d frames lie outside the force log's span: dropped (force_log_outside=drop)",
                        src.name, len(keep) - len(kept), len(keep))
        frames, time_s = frames[keep], time_s[keep]
    if blank_outside_region:
        frames = np.where(mask[None], frames, 0).astype(np.uint8)
    attributes["blank_outside_region"] = bool(blank_outside_region)
    generator = {"name": GENERATOR_NAME, "source": src.name, **clip.source_facts, "pixel_spacing_source": spacing_source}
    return write_clip(out_dir, frames, name=name or src.stem, split=split, time_s=time_s, force_n=force_n,
                      region=mask, pixel_spacing_mm=spacing_mm, generator=generator, attributes=attributes,
                      progress=progress)


def read_clip(src: str | Path, *, format: str = "auto", progress: bool = True) -> Clip:
    """``src`` read by the reader ``format`` names (``"auto"``: a video by its suffix, anything else as DICOM)."""
    src = Path(src)
    if format not in FORMATS:
        raise ValueError(f"format={format!r}: expected one of {', '.join(FORMATS)}")
    video = format == "video" or (format == "auto" and src.suffix.lower() in VIDEO_SUFFIXES)
    return read_video(src, progress=progress) if video else read_dicom(src, progress=progress)


def _spacing(src: Path, clip: Clip, override: float | None) -> tuple[float, str, list[float] | None]:
    """``(dataset.json's mm per pixel, its source, the file's (x, y) mm or None)``."""
    xy = list(clip.pixel_spacing_mm) if clip.pixel_spacing_mm is not None else None
    if override is not None:
        return float(override), "override", xy
    if xy is None:
        log.warning("%s: no pixel spacing known (no ultrasound region in cm, no PixelSpacing); dataset.json records "
                    "the placeholder %g mm (pixel_spacing_source: unknown); give pixel_spacing_mm= to set it",
                    src.name, UNKNOWN_SPACING_MM)
        return UNKNOWN_SPACING_MM, "unknown", None
    dx, dy = xy
    if abs(dx - dy) > 0.01 * max(dx, dy):
        log.warning("%s: anisotropic pixels (x %.4g mm, y %.4g mm): dataset.json records their mean, sequence.json "
                    "both (pixel_spacing_xy_mm)", src.name, dx, dy)
        return 0.5 * (dx + dy), clip.spacing_source, xy
    return dx, clip.spacing_source, xy


def _times(src: Path, clip: Clip, frame_rate_hz: float | None, *, needed: bool) -> tuple[np.ndarray, str]:
    """``((N,) seconds, their source)``; a placeholder of 1 s per frame when unknown (an error when a force log
    needs real times)."""
    n = len(clip)
    if frame_rate_hz is not None:
        return np.arange(n) / float(frame_rate_hz), "override"
    if clip.time_s is not None:
        return np.asarray(clip.time_s, np.float64), clip.time_source
    if needed:
        raise ValueError(f"{src}: states no frame time (no FrameTime, FrameTimeVector, CineRate or frame rate), so a "
                         "force log cannot be aligned to it; give frame_rate_hz=")
    log.warning("%s: states no frame time; meta.csv's time_s is the frame number (1 s per frame, frame_time_source: "
                "unknown); give frame_rate_hz= to set it", src.name)
    return np.arange(n, dtype=np.float64), "unknown"


def _uniform_step(time_s: np.ndarray) -> float | None:
    """The frame interval (s) when the frames are evenly spaced in time, else ``None``."""
    if len(time_s) < 2:
        return None
    steps = np.diff(time_s)
    return float(steps.mean()) if np.allclose(steps, steps.mean(), rtol=1e-6, atol=1e-9) else None
