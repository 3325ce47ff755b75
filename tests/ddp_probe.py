"""A callback for tests/test_ddp.py, given to a training run as ``+callbacks.probe._target_=tests.ddp_probe.Probe``:
each process records a fingerprint of every training item it saw and of its final weights; with ``signal_rank``,
that process sends itself SIGTERM after training step ``signal_at_step`` (as a cluster stopping one task)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
from pathlib import Path

import lightning as L
import torch


def fingerprint(tensor: torch.Tensor) -> str:
    return hashlib.sha256(tensor.detach().cpu().contiguous().numpy().tobytes()).hexdigest()[:16]


class Probe(L.Callback):
    def __init__(self, out_dir: str, signal_rank: int | None = None, signal_at_step: int = 1):
        self.out_dir = Path(out_dir)
        self.items: list[str] = []
        self.signal_rank, self.signal_at_step = signal_rank, signal_at_step

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self.items += [fingerprint(image) for image in batch["reference"]]
        if trainer.global_rank == self.signal_rank and trainer.global_step == self.signal_at_step:
            os.kill(os.getpid(), signal.SIGTERM)  # handled before this step ends, as a signal arriving mid-step

    def on_train_end(self, trainer, pl_module):
        weights = hashlib.sha256()
        for name, value in sorted(pl_module.state_dict().items()):
            weights.update(name.encode() + fingerprint(value).encode())
        record = {"rank": trainer.global_rank, "world": trainer.world_size, "items": self.items,
                  "weights": weights.hexdigest(), "steps": trainer.global_step}
        self.out_dir.mkdir(parents=True, exist_ok=True)
        (self.out_dir / f"rank{trainer.global_rank}.json").write_text(json.dumps(record))
