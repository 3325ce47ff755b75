"""Reading torch files a user points at (weights, checkpoints): local only, one clear error each."""

from __future__ import annotations

from pathlib import Path

import torch

# The entry that marks each kind of usflow checkpoint (the task that writes it) → what a message calls that file
USFLOW_FILES = {
    "registrar": "a usflow registration checkpoint or weights file (for usflow.register)",
    "segmenter": "a usflow segmentation checkpoint (for usflow.segment)",
    "generator": "a usflow Phy-UGen synthesis checkpoint",
}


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
        raise ValueError(f"{argument}={path}: expected {expected}, got a file torch cannot read "
                         f"({type(err).__name__}: not a torch file, or a corrupt or truncated one)") from None


def describe_torch_file(contents) -> str:
    """What :func:`load_torch_file` read, in a few words for an error message: which usflow checkpoint, a plain
    state dict, or the type of anything else."""
    if isinstance(contents, dict):
        kind = next((what for key, what in USFLOW_FILES.items() if key in contents), None)
        if kind is not None:
            return kind
        if contents and all(torch.is_tensor(v) for v in contents.values()):
            return f"a plain state dict of {len(contents)} tensors (e.g. {next(iter(contents))!r})"
        return f"a dict with keys {', '.join(map(repr, list(contents)[:4]))}{', ...' if len(contents) > 4 else ''}"
    return f"a {type(contents).__name__}"


def load_state_dict_exactly(module: torch.nn.Module, state: dict, *, argument: str, path: str | Path,
                            expected: str) -> None:
    """``module.load_state_dict(state)`` when ``state`` holds exactly the module's entries at the module's shapes;
    otherwise a one-line ValueError naming ``argument``'s file, what was ``expected`` and the first difference
    (never torch's many-line message)."""
    own = module.state_dict()
    missing = [k for k in own if k not in state]
    unexpected = [k for k in state if k not in own]
    reshaped = [k for k in own if k in state and _shape(state[k]) != _shape(own[k])]
    if missing or unexpected or reshaped:
        if reshaped:
            example = f"{reshaped[0]!r} is {_shape(state[reshaped[0]])}, expected {_shape(own[reshaped[0]])}"
        else:
            example = f"e.g. {(missing or unexpected)[0]!r}"
        raise ValueError(f"{argument}={path}: does not match {expected} ({len(missing)} missing, {len(unexpected)} "
                         f"unexpected, {len(reshaped)} of another shape; {example})")
    module.load_state_dict(state)


def _shape(value) -> tuple[int, ...] | None:
    """A state-dict entry's shape (``None`` for an entry that is not a tensor)."""
    return tuple(value.shape) if torch.is_tensor(value) else None
