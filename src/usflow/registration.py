"""``usflow.register``: one call to register ultrasound images with any method.

Returns flows in the project convention (:mod:`usflow.flow`): ``deformed(x) ≈ reference(x + u(x))``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from usflow.baselines import DISRegistrar, FarnebackRegistrar, IdentityRegistrar
from usflow.baselines.base import Registrar
from usflow.baselines.demons import DemonsRegistrar
from usflow.flow import flow_to_numpy, flow_to_torch
from usflow.inference import InferenceRegistrar, checked_device
from usflow.models.flownet import FlowNetRegistrar
from usflow.models.raft import RAFTRegistrar
from usflow.result_files import write_atomic
from usflow.torch_files import describe_torch_file, load_state_dict_exactly, load_torch_file

CLASSICAL = {"farneback": FarnebackRegistrar, "dis": DISRegistrar, "demons": DemonsRegistrar, "identity": IdentityRegistrar}
NETWORKS = {"uraft": RAFTRegistrar, "flownet": FlowNetRegistrar}  # a method name → the one network it runs
METHODS = (*NETWORKS, "pipeline", *CLASSICAL)
MIN_SIDE = 16  # px; smaller images are refused (the networks pad any size from here up to what they need)


def register(
    reference: np.ndarray,
    deformed: np.ndarray,
    method: str = "uraft",
    checkpoint: str | None = None,
    num_iters: int | None = None,
    flow_init: np.ndarray | None = None,
    stop_below_px: float | None = None,
    device: str = "cpu",
    precision: str = "float32",
) -> np.ndarray:
    """Flow ``(H, W, 2)`` float32 with ``deformed(x) ≈ reference(x + flow(x))``.

    ``reference``, ``deformed``: 2-D grayscale arrays of one shape, uint8 (0–255) or float in [0, 1], at least
    16 px per side; any size (the networks pad to what they need, e.g. RAFT to multiples of 8 and 128 px, and crop
    the flow back). Anything else (NaN, an empty or 3-D array, two shapes) is a one-line ValueError naming it.
    ``method``: "uraft" — the network alone, one RAFT pass (needs ``checkpoint``, a training checkpoint or
    weights file of a network, e.g. ``weights/uraft.pt``); "pipeline" — any trained or classical pipeline
    from its ``checkpoint`` (e.g. a network followed by classical steps), reported under its own name;
    "flownet" — the unsupervised FlowNet baseline alone (its ``checkpoint``, ``model=flownet``);
    "farneback", "dis", "demons", "identity". ``num_iters``: RAFT update iterations of a "uraft" network
    (``None``: as trained), and with ``stop_below_px`` adaptive: at most ``num_iters``, stopping once an update
    moves the flow by less than that many px on average (video tracking from a warm start needs few);
    ``flow_init`` (a warm start, ``(H, W, 2)``, e.g. the previous frame's flow) applies to every method but
    "identity". ``device``: where the network runs ("cpu", "cuda"; classical steps run on the CPU); ``precision``:
    "float32", or "bfloat16" / "float16" autocast (RAFT's correlation stays in float32; for GPUs). The prepared
    registrar (:class:`usflow.inference.InferenceRegistrar`) is kept for later calls with the same settings.
    """
    return _register(
        as_unit_float(reference, "reference", batch=False)[None],
        as_unit_float(deformed, "deformed", batch=False)[None],
        batch=False,
        method=method,
        checkpoint=checkpoint,
        num_iters=num_iters,
        flow_init=None if flow_init is None else np.asarray(flow_init)[None],
        stop_below_px=stop_below_px,
        device=device,
        precision=precision,
    )[0]


def register_batch(
    references: np.ndarray,
    deformeds: np.ndarray,
    method: str = "uraft",
    checkpoint: str | None = None,
    num_iters: int | None = None,
    flow_init: np.ndarray | None = None,
    batch_size: int = 8,
    stop_below_px: float | None = None,
    device: str = "cpu",
    precision: str = "float32",
) -> np.ndarray:
    """Many pairs at once: ``(N, H, W)`` arrays → ``(N, H, W, 2)`` flows (``flow_init`` ``(N, H, W, 2)``), in
    batches of ``batch_size``; the other arguments as in :func:`register`."""
    return _register(as_unit_float(references, "references"), as_unit_float(deformeds, "deformeds"),
                     batch=True, method=method, checkpoint=checkpoint, num_iters=num_iters,
                     flow_init=flow_init, batch_size=batch_size, stop_below_px=stop_below_px,
                     device=device, precision=precision)


def _register(
    ref: np.ndarray,
    dfm: np.ndarray,
    *,
    batch: bool,
    method: str,
    checkpoint: str | None,
    num_iters: int | None,
    flow_init: np.ndarray | None,
    batch_size: int = 8,
    stop_below_px: float | None = None,
    device: str = "cpu",
    precision: str = "float32",
) -> np.ndarray:
    """:func:`register_batch` of images already through :func:`as_unit_float` (float32 ``(N, H, W)``); ``batch``:
    whether they came from :func:`register_batch` (errors name its arguments) or are one pair of :func:`register`."""
    names = ("references", "deformeds") if batch else ("reference", "deformed")

    def shown(images: np.ndarray) -> tuple[int, ...]:
        return images.shape if batch else images.shape[1:]

    if ref.shape != dfm.shape:
        raise ValueError(f"{names[1]}: expected the shape of {names[0]} {shown(ref)}, got {shown(dfm)} (shapes differ)")
    if min(ref.shape[1:]) < MIN_SIDE:
        raise ValueError(f"{names[0]}: expected images of at least {MIN_SIDE} px per side, got {shown(ref)}")
    init = None
    if flow_init is not None:
        init = np.asarray(flow_init, np.float32)
        if init.shape != (*ref.shape, 2):
            raise ValueError(f"flow_init: expected shape {(*ref.shape, 2)}, got {init.shape}")
        if not np.isfinite(init).all():
            raise ValueError(f"flow_init: expected finite flows in px, got {np.count_nonzero(~np.isfinite(init))} NaN "
                             "or infinite value(s)")
        if method == "identity":
            raise ValueError("flow_init: method='identity' takes no warm start")
    run = _prepared(registrar_for(method, checkpoint, num_iters, stop_below_px), checked_device(device), precision)
    out = []
    for start in range(0, len(ref), batch_size):
        sl = slice(start, start + batch_size)
        d = torch.from_numpy(dfm[sl])[:, None]
        r = torch.from_numpy(ref[sl])[:, None]
        out.append(flow_to_numpy(run(d, r, None if init is None else flow_to_torch(init[sl]))))
    return np.concatenate(out).astype(np.float32)


@lru_cache(maxsize=8)
def _prepared(net: Registrar, device: torch.device, precision: str) -> InferenceRegistrar:
    """One :class:`InferenceRegistrar` per registrar :func:`registrar_for` keeps, device and precision."""
    return InferenceRegistrar(net, device=device, precision=precision)


def registrar_for(method: str, checkpoint: str | None = None, num_iters: int | None = None,
                  stop_below_px: float | None = None) -> Registrar:
    """The registrar that :func:`register` runs for ``method`` (arguments as there). A network is built once per
    (checkpoint file version, ``num_iters``, ``stop_below_px``) and reused by later calls (building one costs about
    50 ms), a classical method once; each is in eval mode and shared, so treat it as read-only."""
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if method != "uraft" and (num_iters is not None or stop_below_px is not None):
        raise ValueError(f"num_iters, stop_below_px: apply to method='uraft'; {method!r} runs as it is")
    if method in CLASSICAL:
        if checkpoint is not None:
            raise ValueError(f"checkpoint: method={method!r} has no weights; a checkpoint is for 'uraft' or 'pipeline'")
        return _classical(method)
    if checkpoint is None:
        raise ValueError(f"checkpoint: method={method!r} needs a trained checkpoint or weights file (e.g. weights/uraft.pt)")
    target = str(read_checkpoint(checkpoint)["registrar"].get("target"))
    if method in NETWORKS and target != class_target(NETWORKS[method]):  # checked before anything is built
        raise ValueError(f"checkpoint={checkpoint}: holds a {target.rpartition('.')[2]}, not the {NETWORKS[method].__name__} "
                         f"network alone of method={method!r}; use method='pipeline' for it")
    path = Path(checkpoint).resolve()
    return _built_registrar(path, path.stat().st_mtime_ns, num_iters, stop_below_px)


@lru_cache(maxsize=None)
def _classical(method: str) -> Registrar:
    """The classical registrar of ``method`` at its defaults, built once."""
    return CLASSICAL[method]()


@lru_cache(maxsize=8)
def _built_registrar(path: Path, mtime_ns: int, num_iters: int | None, stop_below_px: float | None) -> Registrar:
    """:func:`load_registrar`, once per file version and iteration setting."""
    net = load_registrar(path, num_iters=num_iters)
    return net if stop_below_px is None else net.with_iterations(net.num_iters, stop_below_px)


def read_checkpoint(checkpoint: str | Path) -> dict:
    """A validated :class:`~usflow.tasks.registration.RegistrationTask` training checkpoint.

    Read once per file version (path and modification time), so a retrained checkpoint is re-read.
    """
    path = Path(checkpoint)
    return _read_checkpoint(path, path.stat().st_mtime_ns if path.is_file() else None)


@lru_cache(maxsize=4)
def _read_checkpoint(path: Path, mtime_ns: int | None) -> dict:
    expected = "a usflow registration checkpoint or weights file"
    ckpt = load_torch_file(path, argument="checkpoint", expected=expected)
    if not isinstance(ckpt, dict) or "registrar" not in ckpt or "state_dict" not in ckpt:
        raise ValueError(f"checkpoint={path}: expected {expected} ('registrar' and 'state_dict' entries, e.g. "
                         f"weights/uraft.pt), got {describe_torch_file(ckpt)}")
    return ckpt


def export_weights(checkpoint: str | Path, out_path: str | Path, name: str | None = None,
                   input_scale: float | None = None, num_iters: int | None = None) -> Path:
    """Write the network of a training checkpoint alone (no optimiser state): a file
    :func:`register` and :func:`load_registrar` read like the checkpoint, named ``name`` in tables (default: the
    run's name). A U-RAFT network's test-time settings (:class:`usflow.models.raft.RAFTRegistrar`; ``None``: as
    trained): ``input_scale``, its frames resampled by this factor; ``num_iters``, its update iterations, the
    default of :func:`register`. Written atomically; refuses to overwrite."""
    out_path = _new_file(out_path)
    ckpt = read_checkpoint(checkpoint)
    record = ckpt["registrar"]
    if input_scale is not None or num_iters is not None:
        record = _record_at_test_settings(record, checkpoint, input_scale, num_iters)
    return _write_weights(out_path, record, {k: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")},
                          name or ckpt.get("hyper_parameters", {}).get("name", out_path.stem), **_simulator_version(ckpt))


def _record_at_test_settings(record: dict, checkpoint: str | Path, input_scale: float | None,
                             num_iters: int | None) -> dict:
    """A U-RAFT network's :func:`registrar_record` run at ``input_scale`` and with ``num_iters`` (each ``None``:
    unchanged); a one-line error naming ``checkpoint`` for any other registrar."""
    net = build_registrar(record)
    if not hasattr(net, "with_input_scale"):
        setting = "input_scale" if input_scale is not None else "num_iters"
        raise ValueError(f"{setting}: {checkpoint} holds a {type(net).__name__}, not a U-RAFT network alone")
    if input_scale is not None:
        net = net.with_input_scale(input_scale)
    if num_iters is not None:
        net = net.with_iterations(num_iters, net.stop_below_px)
    return registrar_record(net)


def average_weights(checkpoints: Sequence[str | Path], out_path: str | Path, name: str | None = None) -> Path:
    """Write the uniform average of the networks of several checkpoints or weights files of one registrar (a
    "model soup": fine-tunes of one start, averaged into one network of the same cost), named ``name`` in tables
    (default: the file's stem). Every file must record the same registrar and parameters of the same shapes;
    anything else is a one-line error naming the file. Written atomically; refuses to overwrite."""
    if isinstance(checkpoints, (str, Path)) or len(checkpoints) < 2:
        raise ValueError(f"checkpoints: expected a list of at least two files to average, got {checkpoints!r}")
    out_path = _new_file(out_path)
    records = [read_checkpoint(c) for c in checkpoints]
    states = [{k: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")} for ckpt in records]
    first, record, shapes = checkpoints[0], records[0]["registrar"], _shapes(states[0])
    for path, ckpt, state in zip(checkpoints[1:], records[1:], states[1:]):
        if ckpt["registrar"] != record:
            raise ValueError(f"checkpoints: {path} records {ckpt['registrar']}, but {first} records {record}")
        if _shapes(state) != shapes:
            raise ValueError(f"checkpoints: {path}'s network has other parameters or shapes than {first}'s")
    averaged = {k: torch.stack([s[k].float() for s in states]).mean(dim=0).to(v.dtype) for k, v in states[0].items()}
    return _write_weights(out_path, record, averaged, name or out_path.stem, **_simulator_version(records[0]))


def _shapes(state_dict: dict) -> dict[str, tuple[int, ...]]:
    """Each tensor's shape, by name."""
    return {k: tuple(v.shape) for k, v in state_dict.items()}


def _simulator_version(ckpt: dict) -> dict:
    """The ``simulator_version`` entry of a checkpoint, to copy into a weights file made from it (empty if none)."""
    return {"simulator_version": ckpt["simulator_version"]} if "simulator_version" in ckpt else {}


def save_registrar(net: Registrar, out_path: str | Path, name: str | None = None) -> Path:
    """Write a registrar built in Python (trained or not, e.g. a pipeline of classical stages) as a weights file that
    :func:`register` and :func:`load_registrar` read, named ``name`` in tables (default: the file's stem). Written
    atomically; refuses to overwrite."""
    out_path = _new_file(out_path)
    return _write_weights(out_path, registrar_record(net), {f"net.{k}": v for k, v in net.state_dict().items()},
                          name or out_path.stem)


def _new_file(out_path: str | Path) -> Path:
    """``out_path`` as a Path; a one-line FileExistsError if something is there (nothing is written over)."""
    out_path = Path(out_path)
    if out_path.exists():
        raise FileExistsError(f"out_path={out_path}: exists; choose a new file name")
    return out_path


def _write_weights(out_path: Path, record: dict, state_dict: dict, name: str, **extra) -> Path:
    """A weights file: the registrar's ``record``, its ``net.``-prefixed ``state_dict``, its ``name``, ``extra``
    entries; written atomically."""
    weights = {"registrar": record, "state_dict": state_dict, "hyper_parameters": {"name": name}, **extra}
    return write_atomic(out_path, lambda partial: torch.save(weights, partial))


def registrar_record(net: Registrar) -> dict:
    """How to rebuild ``net`` (its class and its ``config``), as checkpoints record it for :func:`load_registrar`."""
    return {"target": class_target(type(net)), "kwargs": getattr(net, "config", {})}


def class_target(cls: type) -> str:
    """The import path a :func:`registrar_record` names a registrar class by."""
    return f"{cls.__module__}.{cls.__qualname__}"


def build_registrar(record: Mapping) -> Registrar:
    """The registrar (untrained) that a :func:`registrar_record` describes; anything else is a one-line error."""
    if not isinstance(record, Mapping) or "target" not in record:
        raise ValueError(f"registrar: expected a registrar or a {{target, kwargs}} record, got {record!r}")
    module_name, _, class_name = str(record["target"]).rpartition(".")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError, ValueError):
        raise ValueError(f"registrar: no registrar class {record['target']!r}") from None
    if not (isinstance(cls, type) and issubclass(cls, Registrar)):
        raise ValueError(f"registrar: {record['target']!r} is not a Registrar")
    kwargs = dict(record.get("kwargs") or {})
    try:
        return cls(**kwargs)
    except TypeError as err:  # a record of another usflow version, whose options this class no longer takes
        raise ValueError(f"registrar: {record['target']} does not take the recorded options {sorted(kwargs)} ({err})") from None


def frozen_registrar(checkpoint: str | Path) -> Registrar:
    """:func:`load_registrar` with every parameter frozen: a trained network as a fixed pipeline stage (e.g. the
    guide of a network trained on its output), which training leaves unchanged and in eval mode."""
    net = load_registrar(checkpoint)
    for p in net.parameters():
        p.requires_grad_(False)
    return net


def load_registrar(checkpoint: str | Path, *, num_iters: int | None = None) -> Registrar:
    """The network of a training checkpoint, rebuilt from what the checkpoint records, in eval mode.

    ``num_iters``: update iterations of an iterative network (RAFT) at test time; ``None`` keeps the
    training value. RAFT is usually trained with few iterations and tested with more.
    """
    ckpt = read_checkpoint(checkpoint)
    record = ckpt["registrar"]
    if num_iters is not None and "num_iters" in record["kwargs"]:
        record = {**record, "kwargs": {**record["kwargs"], "num_iters": num_iters}}
    net = build_registrar(record)
    state = {k.removeprefix("net."): v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    load_state_dict_exactly(net, state, argument="checkpoint", path=checkpoint,
                            expected=f"the {str(record['target']).rpartition('.')[2]} it records")
    return net.eval()


def as_unit_float(images, name: str, *, batch: bool = True) -> np.ndarray:
    """Images ``(N, H, W)`` (``batch``) or one image ``(H, W)``, uint8 (0–255) or float in [0, 1] → float32 in
    [0, 1] of the same shape; anything else (another number of axes, an empty array, another dtype, NaN or values
    outside [0, 1]) is a one-line ValueError naming ``name``."""
    arr = np.asarray(images)
    layout = "images (N, H, W)" if batch else "image (H, W)"
    if arr.ndim != (3 if batch else 2):
        raise ValueError(f"{name}: expected 2-D grayscale {layout}, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty grayscale {layout}, got shape {arr.shape}")
    if arr.dtype == np.uint8:
        return arr.astype(np.float32) / 255.0
    if not np.issubdtype(arr.dtype, np.floating):
        raise ValueError(f"{name}: expected uint8 or float images, got dtype {arr.dtype}")
    bad = int(np.count_nonzero(~np.isfinite(arr)))
    if bad:
        raise ValueError(f"{name}: float images must be finite and within [0, 1] (uint8 for 0–255), got {bad} NaN or "
                         f"infinite value(s)")
    low, high = float(arr.min()), float(arr.max())
    if low < 0 or high > 1:
        raise ValueError(f"{name}: float images must be finite and within [0, 1] (uint8 for 0–255), got values in "
                         f"[{low:g}, {high:g}]")
    return arr.astype(np.float32)
