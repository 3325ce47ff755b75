"""Import real scanner data (DICOM ultrasound images and cine loops, videos) into the usflow dataset format.

One module a job: :mod:`.dicom` and :mod:`.video` read a file into a :class:`~.clip.Clip` (grayscale frames and
facts), :mod:`.force_log` aligns a force log to the frames, :mod:`.region` finds the imaging region, :mod:`.writer`
writes the dataset, :mod:`.importer` runs them in order (``python import.py``).
"""

from .clip import Clip
from .dicom import read_dicom
from .force_log import ForceLog, align_forces, read_force_log
from .importer import import_scan, read_clip
from .region import annotation_mask, box_mask, imaging_region
from .video import read_video
from .writer import write_clip

__all__ = ["Clip", "ForceLog", "align_forces", "annotation_mask", "box_mask", "import_scan", "imaging_region",
           "read_clip", "read_dicom", "read_force_log", "read_video", "write_clip"]
