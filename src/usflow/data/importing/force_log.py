"""A force/torque log (CSV ``time_s,force_n``) aligned by timestamp to a clip's frames.

Clocks: the frames' ``time_s`` count from the first frame; ``clock_offset_s`` is added to the log's times to put
them on that clock (``t_frame = t_log + clock_offset_s``). Each frame's force is the log linearly interpolated at
its time. A frame outside the log's span is an error, or (``outside="drop"``) left out of the import.

The dataset format's ``force_n`` is the pressing force, never negative. A sensor's bias makes a log dip below 0 N
where the probe is off the skin; those samples are read as 0 N (no contact), with one warning saying how many.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

COLUMNS = ("time_s", "force_n")
OUTSIDE = ("error", "drop")


@dataclass(frozen=True)
class ForceLog:
    """A validated force log: ``time_s`` ``(M,)`` strictly increasing seconds, ``force_n`` ``(M,)`` newtons."""

    path: Path
    time_s: np.ndarray
    force_n: np.ndarray


def read_force_log(path: str | Path) -> ForceLog:
    """Read and validate ``path``; a one-line :class:`ValueError` naming the file (and line) otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"force_log={path}: no such file (expected a CSV with columns {','.join(COLUMNS)})")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = [c.strip() for c in (reader.fieldnames or [])]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise ValueError(f"force_log={path}: missing column(s) {', '.join(missing)}; expected a header "
                             f"{','.join(COLUMNS)} (found {','.join(header) or 'none'})")
        reader.fieldnames = header
        values = []
        for line, row in enumerate(reader, start=2):
            try:
                t, f = float(row["time_s"]), float(row["force_n"])
            except (TypeError, ValueError):
                raise ValueError(f"force_log={path}: line {line}: time_s={row['time_s']!r}, force_n={row['force_n']!r}: "
                                 "expected numbers") from None
            if not (math.isfinite(t) and math.isfinite(f)):
                raise ValueError(f"force_log={path}: line {line}: expected finite numbers, got {t}, {f}")
            if values and t <= values[-1][0]:
                raise ValueError(f"force_log={path}: line {line}: time_s={t:g} does not increase "
                                 f"(previous {values[-1][0]:g}); expected strictly increasing times")
            values.append((t, f))
    if len(values) < 2:
        raise ValueError(f"force_log={path}: {len(values)} row(s); expected at least 2 to interpolate between")
    arr = np.asarray(values, np.float64)
    negative = arr[:, 1] < 0
    if negative.any():
        log.warning("force_log=%s: %d of %d samples below 0 N (min %.3g N) read as 0 N: no pressing force (sensor bias "
                    "off the skin)", path, negative.sum(), len(arr), arr[:, 1].min())
    return ForceLog(path=path, time_s=arr[:, 0], force_n=np.maximum(arr[:, 1], 0.0))


def align_forces(frame_time_s: np.ndarray, log: ForceLog, *, clock_offset_s: float = 0.0,
                 outside: str = "error") -> tuple[np.ndarray, np.ndarray]:
    """Each frame's force from ``log``.

    Args:
        frame_time_s: ``(N,)`` frame times (s, the clip's clock).
        clock_offset_s: added to the log's times to put them on the frames' clock.
        outside: ``"error"`` (a frame outside the log's span raises one line) or ``"drop"`` (such frames are left out).

    Returns:
        ``(keep, force_n)``: bool ``(N,)``, the frames kept, and ``(K,)`` newtons for them (K = ``keep.sum()``).
    """
    if outside not in OUTSIDE:
        raise ValueError(f"force_log_outside={outside!r}: expected one of {', '.join(OUTSIDE)}")
    times = np.asarray(frame_time_s, np.float64)
    log_t = log.time_s + float(clock_offset_s)
    eps = 1e-9 * max(1.0, float(np.abs(log_t).max()))
    keep = (times >= log_t[0] - eps) & (times <= log_t[-1] + eps)
    if not keep.all():
        bad = np.flatnonzero(~keep)
        if outside == "error" or not keep.any():
            what = ("set force_clock_offset_s or force_log_outside=drop" if outside == "error"
                    else "no frame is inside it to keep; check force_clock_offset_s")
            raise ValueError(
                f"force_log={log.path}: {len(bad)} of {len(times)} frames (frame {bad[0]}, t={times[bad[0]]:g} s, ...) "
                f"lie outside the log's span [{log_t[0]:g}, {log_t[-1]:g}] s on the frames' clock "
                f"(force_clock_offset_s={clock_offset_s:g}); {what}")
    return keep, np.interp(times[keep], log_t, log.force_n)
