"""U-RAFT (a :class:`~usflow.models.raft.RAFTRegistrar` checkpoint or weights file) as an ONNX model.

    python -m usflow.export CHECKPOINT OUT.onnx [--height 256] [--width 256] [--num-iters K] [--opset 18]

The model has fixed shapes: inputs ``deformed`` and ``reference``, float32 ``(1, 1, H, W)`` in [0, 1]; output
``flow``, float32 ``(1, 2, H, W)`` in px with ``deformed(x) ≈ reference(x + flow(x))`` (the project convention).
The padding to multiples of 8 and to RAFT's minimum size, the crop back and the ``num_iters`` update iterations
(unrolled; no adaptive stopping) are inside the graph, so it computes what ``RAFTRegistrar.forward`` computes
for that size.

Exporter: ``torch.onnx.export(..., dynamo=True)`` (the ``torch.export``-based one, torch's default; it needs
``onnxscript``, from the ``export`` extra). It implements opset 18 and later (a lower ``opset_version`` is silently
kept at 18), above the 16 that ``GridSample`` needs. The legacy TorchScript exporter is deprecated for removal.
"""

from __future__ import annotations

import argparse
import importlib.util
import warnings
from pathlib import Path

import torch

from usflow.models.raft import RAFTRegistrar
from usflow.registration import MIN_SIDE, load_registrar
from usflow.result_files import write_atomic

__all__ = ["MIN_OPSET", "export_onnx", "main"]

MIN_OPSET = 18  # the dynamo exporter's lowest (GridSample needs 16)
INPUT_NAMES = ("deformed", "reference")
OUTPUT_NAMES = ("flow",)


def export_onnx(checkpoint: str | Path, out_path: str | Path, *, height: int = 256, width: int = 256,
                num_iters: int | None = None, opset: int = MIN_OPSET) -> Path:
    """Write the RAFT network of ``checkpoint`` as an ONNX model for ``(1, 1, height, width)`` inputs
    ``deformed`` and ``reference`` → ``flow`` ``(1, 2, height, width)``; returns ``out_path``.

    ``num_iters``: update iterations unrolled in the graph (``None``: as the file records). ``out_path`` is never
    written over (:func:`usflow.result_files.write_atomic`: written beside it, then renamed). Bad arguments are a
    one-line ``ValueError`` (``FileNotFoundError`` for a missing checkpoint, ``FileExistsError`` for an existing
    ``out_path``), raised before the export (tens of seconds) starts.
    """
    _check_arguments(height, width, opset)
    net = _raft_network(checkpoint, num_iters)
    example = (torch.zeros(1, 1, height, width), torch.zeros(1, 1, height, width))  # traced for shapes only
    return write_atomic(out_path, lambda partial: _export(net, example, partial, opset))


def _check_arguments(height: int, width: int, opset: int) -> None:
    """One-line ValueErrors for sizes below :data:`~usflow.registration.MIN_SIDE` px or an opset below
    :data:`MIN_OPSET`; an ImportError naming the extra when ``onnxscript`` is missing."""
    for name, value in (("height", height), ("width", width)):
        if value < MIN_SIDE:
            raise ValueError(f"{name}: expected at least {MIN_SIDE} px, got {value}")
    if opset < MIN_OPSET:
        raise ValueError(f"opset: expected >= {MIN_OPSET} (the dynamo exporter's lowest; GridSample needs 16), got {opset}")
    if importlib.util.find_spec("onnxscript") is None:
        raise ImportError("usflow.export needs onnxscript (torch's ONNX exporter): pip install -e '.[export]'")


def _raft_network(checkpoint: str | Path, num_iters: int | None) -> RAFTRegistrar:
    """The checkpoint's RAFT registrar in eval mode, at ``num_iters`` iterations (``None``: as recorded), with
    adaptive stopping (``stop_below_px``) off: the exported loop always runs every iteration."""
    net = load_registrar(checkpoint)
    if not isinstance(net, RAFTRegistrar):
        raise ValueError(f"checkpoint={checkpoint}: expected a U-RAFT network alone (RAFTRegistrar), "
                         f"got {type(net).__name__}")
    return net.with_iterations(net.num_iters if num_iters is None else num_iters)


def _export(net: RAFTRegistrar, example: tuple[torch.Tensor, torch.Tensor], path: Path, opset: int) -> None:
    """``torch.onnx.export`` (dynamo) of ``net(deformed, reference)`` traced on ``example`` ``(1, 1, H, W)`` pairs,
    weights inside the one file ``path``."""
    with warnings.catch_warnings():
        # the correlation pyramid is a module attribute set on each call; traced, it is a value of the graph
        warnings.filterwarnings("ignore", message="The tensor attributes .*corr_pyramid.* were assigned during export")
        torch.onnx.export(net, example, str(path), input_names=list(INPUT_NAMES), output_names=list(OUTPUT_NAMES),
                          opset_version=opset, dynamo=True, external_data=False, verbose=False)


def main(argv: list[str] | None = None) -> None:
    """CLI: export a RAFT checkpoint or weights file to ONNX and print where it wrote and the file size."""
    parser = argparse.ArgumentParser(prog="python -m usflow.export", description=main.__doc__)
    parser.add_argument("checkpoint", help="a usflow checkpoint or weights file of a RAFT network (weights/uraft.pt)")
    parser.add_argument("out", help="the .onnx file to write (never written over)")
    parser.add_argument("--height", type=int, default=256, help="input height, px (fixed in the model)")
    parser.add_argument("--width", type=int, default=256, help="input width, px (fixed in the model)")
    parser.add_argument("--num-iters", type=int, default=None, help="update iterations (default: as trained)")
    parser.add_argument("--opset", type=int, default=MIN_OPSET, help=f"ONNX opset (>= {MIN_OPSET})")
    args = parser.parse_args(argv)
    try:
        path = export_onnx(args.checkpoint, args.out, height=args.height, width=args.width, num_iters=args.num_iters,
                           opset=args.opset)
    except (ValueError, OSError, ImportError) as err:
        parser.error(str(err))
    print(f"wrote {path} ({path.stat().st_size / 2**20:.1f} MiB)")


if __name__ == "__main__":
    main()
