"""Lightning callbacks: registration figures to TensorBoard (validation) and PNG files (test); an early
estimate of the run's length."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import lightning as L
from lightning.pytorch.loggers import TensorBoardLogger

from usflow.eval.figures import registration_panel
from usflow.result_files import save_figure
from usflow.flow import flow_to_numpy

log = logging.getLogger(__name__)


class RegistrationFigures(L.Callback):
    """Draws :func:`~usflow.eval.figures.registration_panel` for the first ``n_pairs`` of each loader.

    Validation: logged to TensorBoard (if that logger is used) every ``every_n_epochs``.
    Test: saved as ``<out_dir>/<method>_<pair set>_<i>.png``; ``out_dir`` defaults to
    ``<trainer.default_root_dir>/figures``.
    """

    def __init__(self, *, n_pairs: int = 2, every_n_epochs: int = 1, out_dir: str | None = None):
        self.n_pairs = n_pairs
        self.every_n_epochs = every_n_epochs
        self.out_dir = out_dir

    def on_validation_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0):
        if batch_idx != 0 or trainer.sanity_checking or trainer.current_epoch % self.every_n_epochs:
            return
        tb = next((lg for lg in trainer.loggers if isinstance(lg, TensorBoardLogger)), None)
        if tb is None:
            return
        for i, fig in enumerate(self._panels(pl_module.name, batch, outputs["flow"])):
            tb.experiment.add_figure(f"val/registration_{i}", fig, global_step=trainer.global_step, close=True)

    def on_test_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0):
        if batch_idx != 0 or not trainer.is_global_zero:  # one process of a data-parallel run writes the figures
            return
        pair_set = pl_module.test_set_name(dataloader_idx)
        out_dir = Path(self.out_dir or Path(trainer.default_root_dir) / "figures")
        for i, fig in enumerate(self._panels(f"{pl_module.name} · {pair_set}", batch, outputs["flow"])):
            save_figure(fig, out_dir / f"{pl_module.name}_{pair_set}_{i}.png")

    def _panels(self, title: str, batch: dict, flow):
        flows = flow_to_numpy(flow)
        for i in range(min(self.n_pairs, len(flows))):
            gt = flow_to_numpy(batch["flow"][i]) if "flow" in batch else None
            label = f"{title}: {float(batch['force_reference'][i]):.1f} N → {float(batch['force_deformed'][i]):.1f} N"
            yield registration_panel(
                batch["reference"][i, 0].cpu().numpy(),
                batch["deformed"][i, 0].cpu().numpy(),
                flows[i],
                gt_flow=gt,
                title=label,
            )


class TrainingTimeEstimate(L.Callback):
    """Says early how long the run will take here: after ``after_steps`` timed training steps (the first
    ``skip`` steps, warm-up, are not timed), logs the mean time per step and the run's estimated length
    (``trainer.max_steps`` steps, validation not counted) in minutes."""

    def __init__(self, *, after_steps: int = 5, skip: int = 2):
        if after_steps < 1 or skip < 0:
            raise ValueError(f"after_steps, skip: expected >= 1 and >= 0, got {after_steps}, {skip}")
        self.after_steps, self.skip = after_steps, skip
        self._times: list[float] = []
        self._start: float | None = None
        self.estimate_min: float | None = None

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self._start = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        if self._start is None or self.estimate_min is not None:
            return
        self._times.append(time.perf_counter() - self._start)
        timed = self._times[self.skip:]
        if len(timed) < self.after_steps or trainer.max_steps is None or trainer.max_steps < 0:
            return
        per_step = sum(timed) / len(timed)
        self.estimate_min = per_step * trainer.max_steps / 60.0
        log.info("training %s: %.2f s per step here, about %.0f min for %d steps (validation not counted)",
                 pl_module.name, per_step, self.estimate_min, trainer.max_steps)
