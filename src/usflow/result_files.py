"""Writing result files (tables, CSV, JSON, figures, checkpoints) atomically: each is written beside its path as
``<name>.partial`` and renamed onto it, so an interrupted writer never leaves a half file under the real name.
A result file that exists is never written over unless the caller says so (a run's own checkpoint, say)."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["partial_path", "write_atomic", "write_text_atomic", "write_csv_atomic", "save_figure"]


def partial_path(path: str | Path) -> Path:
    """Where this process writes ``path`` before renaming it into place: ``<stem>.partial-<pid><suffix>`` (writers
    that pick a format by the suffix, OpenCV's and matplotlib's, still find it; two processes never share one)."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial-{os.getpid()}{path.suffix}")


def write_atomic(path: str | Path, write: Callable[[Path], object], *, overwrite: bool = False) -> Path:
    """``write(partial)`` writes the file's content to the path it is given; it is then renamed to ``path``.

    Without ``overwrite``, an existing ``path`` is a one-line :class:`FileExistsError` and nothing is written.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: exists; results are never written over (choose a new output folder)")
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = partial_path(path)
    try:
        write(partial)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path


def write_text_atomic(path: str | Path, text: str, *, overwrite: bool = False) -> Path:
    """:func:`write_atomic` of a text file."""
    return write_atomic(path, lambda partial: partial.write_text(text), overwrite=overwrite)


def write_csv_atomic(path: str | Path, header: list[str], rows, *, overwrite: bool = False) -> Path:
    """:func:`write_atomic` of a CSV file: ``header``, then each row (a sequence of cells)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(header)
    writer.writerows(rows)
    return write_atomic(path, lambda partial: partial.write_text(text.getvalue(), newline=""), overwrite=overwrite)


def save_figure(fig, path: str | Path, *, dpi: int = 110, overwrite: bool = False) -> Path:
    """:func:`write_atomic` of a matplotlib figure (format from the suffix, PNG by default); the figure is closed."""
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        return write_atomic(path, lambda partial: fig.savefig(partial, dpi=dpi, format=path.suffix[1:] or "png"),
                            overwrite=overwrite)
    finally:
        plt.close(fig)
