"""Read a video file (mp4, avi, mov, ... whatever OpenCV's ``cv2.VideoCapture`` opens) into a
:class:`~usflow.data.importing.clip.Clip`: grayscale frames (OpenCV's ``BGR2GRAY`` luma), times from the
container's frame rate, no pixel spacing (a video does not carry one) and no B-mode box (the whole frame)."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from .clip import Clip, SaturationTracker

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".wmv", ".mpg", ".mpeg", ".webm", ".ogv")


def read_video(path: str | Path, *, progress: bool = True) -> Clip:
    """Decode every frame of ``path`` into uint8 ``(N, H, W)``; times ``(N,)`` = frame / fps (``None`` when the
    container gives no frame rate). A one-line :class:`ValueError` naming the file when it cannot be read."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"src={path}: no such file (expected a DICOM file or a video)")
    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise ValueError(f"{path}: OpenCV cannot open it as a video; expected a video file "
                             f"({', '.join(VIDEO_SUFFIXES)}) or a DICOM file")
        fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
        total = int(capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        fourcc = int(capture.get(cv2.CAP_PROP_FOURCC) or 0)
        frames, tracker = [], SaturationTracker()
        with tqdm(total=total or None, desc=f"decoding {path.name}", unit="frame", disable=not progress) as bar:
            while True:
                ok, bgr = capture.read()
                if not ok:
                    break
                if bgr.ndim == 2:
                    frames.append(bgr.astype(np.uint8))
                else:
                    tracker.update(bgr)
                    frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
                bar.update(1)
    finally:
        capture.release()
    if not frames:
        raise ValueError(f"{path}: OpenCV opened it but read no frame; expected a video with at least one frame")
    if len({f.shape for f in frames}) > 1:
        raise ValueError(f"{path}: its frames change size; expected one frame size for the whole video")
    if np.isfinite(fps) and fps > 0:
        time_s, source = np.arange(len(frames)) / fps, "fps"
    else:
        time_s, source = (np.zeros(1), "single_frame") if len(frames) == 1 else (None, "unknown")
    codec = "".join(chr((fourcc >> 8 * k) & 0xFF) for k in range(4)).strip("\x00 ") if fourcc else ""
    facts = {"format": "video", "codec": codec or None, "n_frames": len(frames)}
    attributes = {"source": path.name, "format": "video", "frame_rate_hz": fps if fps > 0 else None}
    return Clip(frames=np.stack(frames), time_s=time_s, time_source=source, pixel_spacing_mm=None,
                spacing_source="unknown", saturation=tracker.minimum, source_facts=facts, attributes=attributes)
