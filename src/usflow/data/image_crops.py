"""Random crops of still scanner images (DICOM or video files) for known-motion pairs on real speckle.

A network fine-tuned on one phantom sees one kind of speckle and of anatomy. Known-motion pairs
(:mod:`usflow.data.known_motion`) need no ground truth from the scanner, so they can also be made from any real
frame: two copies of it (zero motion), a shifted copy, a smoothly warped copy. :class:`ImageCrops` reads such frames
once and draws square crops centred inside each frame's imaging region (:func:`usflow.data.importing.region.imaging_region`:
the B-mode image without the black around it or burned-in annotations); a crop may still reach past the region's
edge, where the image is black — an anechoic area that moves with the rest by construction.

Files are paths, or ``pydicom-data:<name>`` for a file that the ``pydicom-data`` package ships (installed with
``.[dev]``). The sources of ``shared/data/real_frames.npz`` and the cine loops kept for independent evaluation
(:data:`RESERVED`) are refused: training on them would make those checks meaningless.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usflow.data.importing.importer import read_clip
from usflow.data.importing.region import imaging_region

PACKAGE_PREFIX = "pydicom-data:"
# file-name prefixes never used for training: the frames of real_frames.npz (US1_*, gdcm-US-ALOKA-16*, in every
# encoding pydicom-data ships) and the SonoSite cine loops kept for independent evaluation
RESERVED = ("US1_", "gdcm-US-ALOKA-16", "color3d_jpeg_baseline", "examples_ybr_color")


def resolve_image_file(spec: str) -> Path:
    """The path of ``spec`` (a path, or ``pydicom-data:<name>``); a one-line error if it is missing or reserved."""
    name = Path(spec.removeprefix(PACKAGE_PREFIX)).name
    if name.startswith(RESERVED):
        raise ValueError(f"known_motion_files: {spec} is kept for evaluation (the real-frame checks or the independent "
                         f"cine loops: names starting with {', '.join(RESERVED)}); choose another file")
    if spec.startswith(PACKAGE_PREFIX):
        from pydicom.data import get_testdata_file

        found = get_testdata_file(name, download=False)  # the installed package's files only: never a download
        if found is None:
            raise ValueError(f"known_motion_files: {spec}: no such file in the installed pydicom-data (pip install -e '.[dev]')")
        return Path(found)
    path = Path(spec)
    if not path.is_file():
        raise ValueError(f"known_motion_files: {spec}: no such file; expected a DICOM or video file, or pydicom-data:<name>")
    return path


class ImageCrops:
    """Square ``size`` px crops of the frames of ``files``, each centred on a pixel of its frame's imaging region,
    flipped left–right half of the time (probes are held either way round); float32 ``(size, size)`` in [0, 1]."""

    def __init__(self, files: list[str], size: int):
        if not files:
            raise ValueError("known_motion_files: expected at least one file")
        self.size = int(size)
        self.frames, self.centres = [], []
        for spec in files:
            clip = read_clip(resolve_image_file(spec), progress=False)
            h, w = clip.size
            if min(h, w) < self.size:
                raise ValueError(f"known_motion_files: {spec} is {h}x{w} px, smaller than the {self.size} px training crop")
            region = imaging_region(clip.frames, bbox=clip.bbox, exclude_boxes=clip.exclude_boxes, saturation=clip.saturation)
            rows, cols = np.nonzero(region)
            half = self.size // 2
            centres = np.stack([np.clip(rows, half, h - self.size + half), np.clip(cols, half, w - self.size + half)], axis=1)
            self.frames.append(clip.frames.astype(np.float32) / 255.0)
            self.centres.append(centres)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One crop ``(size, size)``: a random file, frame and centre of its imaging region."""
        which = int(rng.integers(len(self.frames)))
        frames, centres = self.frames[which], self.centres[which]
        frame = frames[int(rng.integers(len(frames)))]
        row, col = centres[int(rng.integers(len(centres)))]
        top, left = int(row) - self.size // 2, int(col) - self.size // 2
        crop = frame[top : top + self.size, left : left + self.size]
        return np.ascontiguousarray(crop[:, ::-1] if rng.uniform() < 0.5 else crop)
