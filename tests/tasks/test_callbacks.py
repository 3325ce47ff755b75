"""The run-length estimate: logged after a few timed steps, from the steps' mean time."""

import logging

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, TensorDataset

from usflow.tasks.callbacks import TrainingTimeEstimate


class Tiny(L.LightningModule):
    name = "tiny"

    def __init__(self):
        super().__init__()
        self.layer = torch.nn.Linear(2, 1)

    def training_step(self, batch, batch_idx):
        return self.layer(batch[0]).pow(2).mean()

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.01)


def test_estimate_is_logged_once_from_the_timed_steps(caplog):
    estimate = TrainingTimeEstimate(after_steps=3, skip=1)
    trainer = L.Trainer(max_steps=20, callbacks=[estimate], logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, accelerator="cpu")
    with caplog.at_level(logging.INFO, logger="usflow.tasks.callbacks"):
        trainer.fit(Tiny(), DataLoader(TensorDataset(torch.rand(64, 2)), batch_size=4))
    lines = [r.getMessage() for r in caplog.records if "s per step here" in r.getMessage()]
    assert len(lines) == 1 and "for 20 steps" in lines[0]
    per_step = sum(estimate._times[1:4]) / 3
    assert estimate.estimate_min == pytest.approx(per_step * 20 / 60)
    with pytest.raises(ValueError, match="after_steps"):
        TrainingTimeEstimate(after_steps=0)
