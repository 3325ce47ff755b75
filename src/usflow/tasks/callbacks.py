"""Lightning callbacks: registration figures to TensorBoard (validation) and PNG files (test)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from lightning.pytorch.loggers import TensorBoardLogger

from usflow.eval.figures import registration_panel, save_figure
from usflow.flow import flow_to_numpy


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
        if batch_idx != 0:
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
