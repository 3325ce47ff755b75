"""Checkpoints that let an interrupted training run resume exactly: written atomically, saved every few minutes
and when the run is stopped (Ctrl-C, SIGTERM), with the random generators' state.

A checkpoint is only taken where the run is consistent: after a training step at which no validation is due, or
at the end of a validation. Lightning restores the model, optimiser, scheduler, step, the loops' progress, the
best-checkpoint record and the data loader's place in its epoch (:mod:`usflow.data.sampling`); the random
generators are restored by :class:`ResumeState`.
"""

from __future__ import annotations

import logging
import os
import random
import signal
import threading
import time
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Checkpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO
from lightning.pytorch.trainer.states import TrainerFn

from usflow.result_files import partial_path

log = logging.getLogger("usflow")

__all__ = ["AtomicCheckpointIO", "LatestCheckpoint", "ResumeState", "TrainingInterrupted", "check_training_checkpoint"]


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's checkpoint writer, atomic: each file is written beside its path and renamed onto it, so a run
    killed while saving leaves the previous checkpoint intact."""

    def save_checkpoint(self, checkpoint: dict, path, storage_options=None) -> None:
        partial = partial_path(path)
        super().save_checkpoint(checkpoint, partial, storage_options)
        os.replace(partial, path)


class TrainingInterrupted(Exception):
    """Training stopped by a signal, after saving ``checkpoint`` at ``step``."""

    def __init__(self, signum: int, checkpoint: Path, step: int):
        self.signum, self.checkpoint, self.step = signum, checkpoint, step
        super().__init__(f"{signal.Signals(signum).name}: training stopped at step {step}, saved {checkpoint}")


class LatestCheckpoint(Checkpoint):
    """``<dirpath>/last.ckpt``: the run's latest consistent state.

    Saved at the end of every validation, every ``every_minutes`` of training (and every ``every_n_steps`` steps
    if given) at a step with no validation due, at the end of training, and on the first Ctrl-C or SIGTERM at the
    next such point, after which training stops with :class:`TrainingInterrupted`. A second Ctrl-C stops at once
    without saving.

    In a data-parallel run every process takes each decision together (a checkpoint is collective): a save when
    any process's clock or step count calls for one, and a stop when any process was signalled, so a SIGTERM to
    one process (a cluster's, or Ctrl-C reaching them all) stops every process after the same step.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, dirpath: str | Path, *, every_minutes: float | None = 5.0, every_n_steps: int | None = None,
                 filename: str = "last.ckpt"):
        if every_minutes is not None and every_minutes <= 0:
            raise ValueError(f"every_minutes: expected a positive number of minutes or null, got {every_minutes}")
        if every_n_steps is not None and (isinstance(every_n_steps, bool) or every_n_steps < 1):
            raise ValueError(f"every_n_steps: expected a number of steps >= 1 or null, got {every_n_steps}")
        self.path = Path(dirpath) / filename
        self.every_minutes, self.every_n_steps = every_minutes, every_n_steps
        self._saved_at = time.monotonic()
        self._requested: int | None = None  # the signal that asked to stop
        self._previous_handlers: dict[int, object] = {}

    def save(self, trainer: L.Trainer) -> None:
        trainer.save_checkpoint(self.path)
        self._saved_at = time.monotonic()

    def on_train_start(self, trainer, pl_module):
        self._saved_at = time.monotonic()
        if _on_main_thread():
            self._previous_handlers = {s: signal.signal(s, self._on_signal) for s in self.SIGNALS}

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        if _validation_due(trainer):
            return  # saved after the validation, which a checkpoint taken now would skip on resume
        step = trainer.global_step
        by_time = self.every_minutes is not None and time.monotonic() - self._saved_at >= 60 * self.every_minutes
        by_steps = self.every_n_steps is not None and step % self.every_n_steps == 0
        due, stop = _any_process(trainer, by_time or by_steps, self._requested is not None)
        self._agree_on_stopping(stop)
        if due or stop:
            self.save(trainer)
        self._stop_if_requested(trainer)

    def on_validation_end(self, trainer, pl_module):
        if trainer.sanity_checking or trainer.state.fn != TrainerFn.FITTING:
            return
        self.save(trainer)
        (stop,) = _any_process(trainer, self._requested is not None)
        self._agree_on_stopping(stop)
        self._stop_if_requested(trainer)

    def on_train_end(self, trainer, pl_module):
        self._restore_handlers()
        self.save(trainer)

    def on_exception(self, trainer, pl_module, exception):
        self._restore_handlers()

    def _on_signal(self, signum, frame):
        if self._requested is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt  # the second Ctrl-C: stop now, without saving
        self._requested = signum
        log.warning("%s: saving %s after this step, then stopping (Ctrl-C again: stop now without saving)",
                    signal.Signals(signum).name, self.path)

    def _agree_on_stopping(self, any_process_asked: bool):
        """A stop asked of any process is asked of all (as SIGTERM where this one had no signal)."""
        if any_process_asked and self._requested is None:
            self._requested = signal.SIGTERM

    def _stop_if_requested(self, trainer):
        if self._requested is not None:
            raise TrainingInterrupted(self._requested, self.path, trainer.global_step)

    def _restore_handlers(self):
        for signum, handler in self._previous_handlers.items():
            signal.signal(signum, handler)
        self._previous_handlers = {}


class ResumeState(L.Callback):
    """What Lightning does not restore by itself, so that a resumed run draws what the uninterrupted run would
    have drawn: the random generators (Python, NumPy, torch CPU and CUDA), saved in every checkpoint, and the
    training loader's place in its epoch when the loader was built before the checkpoint was read (a scheduler
    sized by ``trainer.estimated_stepping_batches`` builds it early, and Lightning then never applies it)."""

    def __init__(self):
        self._pending: dict | None = None

    def state_dict(self) -> dict:
        """Tensors and plain Python values only: Lightning reads checkpoints with ``weights_only``."""
        kind, keys, position, has_gauss, gauss = np.random.get_state()
        numpy_state = {"kind": kind, "keys": torch.from_numpy(keys.astype(np.int64)), "position": int(position),
                       "has_gauss": int(has_gauss), "gauss": float(gauss)}
        state = {"python": random.getstate(), "numpy": numpy_state, "torch": torch.get_rng_state()}
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            state["cuda"] = torch.cuda.get_rng_state_all()
        return state

    def load_state_dict(self, state_dict: dict) -> None:
        self._pending = state_dict  # applied when training starts, after the sanity check

    def on_train_start(self, trainer, pl_module):
        fit_loop = trainer.fit_loop
        if fit_loop._combined_loader_states_to_load and fit_loop._combined_loader is not None:
            fit_loop._combined_loader._load_state_dicts(fit_loop._combined_loader_states_to_load)
            fit_loop._combined_loader_states_to_load = []
        if self._pending is None:
            return
        random.setstate(self._pending["python"])
        n = self._pending["numpy"]
        np.random.set_state((n["kind"], n["keys"].numpy().astype(np.uint32), n["position"], n["has_gauss"], n["gauss"]))
        torch.set_rng_state(self._pending["torch"])
        if "cuda" in self._pending and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(self._pending["cuda"])
        self._pending = None


def check_training_checkpoint(path: Path, task: L.LightningModule, *, argument: str) -> None:
    """A one-line error unless ``path`` is a Lightning training checkpoint of ``task``'s model (the same
    parameters): a corrupt file, a weights file (no training state) or another model's checkpoint is refused
    before training starts."""
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # torch raises several types for a corrupt or foreign file
        raise ValueError(f"{argument}={path}: not a readable Lightning checkpoint ({type(err).__name__})") from None
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise ValueError(f"{argument}={path}: not a Lightning checkpoint (no state_dict)")
    if "loops" not in checkpoint or "optimizer_states" not in checkpoint:
        raise ValueError(f"{argument}={path}: a weights file without training state; resume needs a run's "
                         "checkpoints/last.ckpt (to start from these weights, give them to the model instead)")
    expected, found = set(task.state_dict()), set(checkpoint["state_dict"])
    if expected != found:
        saved = checkpoint.get("hyper_parameters", {}).get("name", "another model")
        missing = sorted(expected - found) or sorted(found - expected)
        raise ValueError(f"{argument}={path}: a checkpoint of {saved!r}, not of {task.name!r} "
                         f"({len(expected ^ found)} parameters differ, e.g. {missing[0]})")


def _validation_due(trainer: L.Trainer) -> bool:
    """Whether Lightning validates right after the current training step (its own rule, from its fit loop)."""
    fit_loop = trainer.fit_loop
    return fit_loop.epoch_loop._should_check_val_fx(fit_loop._data_fetcher)


def _any_process(trainer: L.Trainer, *decisions: bool) -> tuple[bool, ...]:
    """Each of ``decisions`` of this process, or true where any process of a data-parallel run takes it (one
    all-reduce for all of them)."""
    if trainer.world_size == 1:
        return decisions
    votes = torch.tensor([float(d) for d in decisions], device=trainer.strategy.root_device)
    return tuple(bool(v > 0) for v in trainer.strategy.reduce(votes, reduce_op="sum"))


def _on_main_thread() -> bool:
    """Signal handlers can only be installed from the main thread."""
    return threading.current_thread() is threading.main_thread()
