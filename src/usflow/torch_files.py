"""Reading torch files a user points at (weights, checkpoints): local only, one clear error each."""

from __future__ import annotations

from pathlib import Path

import torch


def load_torch_file(path: str | Path, *, argument: str, expected: str):
    """``torch.load`` of a local file onto the CPU, tensors and plain containers only (``weights_only``).

    Errors name the ``argument`` that gave the path and what was ``expected`` there.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{argument}={path}: no such file (expected {expected})")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt or foreign file
        raise ValueError(f"{argument}={path}: not a readable {expected} ({type(err).__name__})") from None
