"""RegistrationTask: the training path (loss contract, optimiser, checkpoints) and its errors."""

import functools

import lightning as L
import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter
from torch import nn
from torch.utils.data import DataLoader

from usflow.baselines import FarnebackRegistrar
from usflow.baselines.base import Registrar
from usflow.flow import warp
from usflow.tasks.registration import RegistrationTask


class GlobalShift(Registrar):
    """A registrar with two parameters: one translation for every pixel."""

    def __init__(self):
        super().__init__()
        self.shift = nn.Parameter(torch.zeros(2))

    def forward(self, deformed, reference):
        b, _, h, w = deformed.shape
        return self.shift.view(1, 2, 1, 1).expand(b, 2, h, w)


class PhotometricL1(nn.Module):
    """|warp(I_r, u) − I_d|, following the task's loss contract."""

    def forward(self, *, net, batch):
        flow = net(batch["deformed"], batch["reference"])
        loss = (warp(batch["reference"], flow) - batch["deformed"]).abs().mean()
        return {"loss": loss}


def _shifted_pairs(n=8, size=48, shift=(2.0, -1.5)):
    rng = np.random.default_rng(0)
    items = []
    for _ in range(n):
        ref = gaussian_filter(rng.random((size, size)), 3).astype(np.float32)
        ref = (ref - ref.min()) / np.ptp(ref)
        flow = np.broadcast_to(np.asarray(shift, np.float32), (size, size, 2))
        items.append({"reference": torch.from_numpy(ref)[None], "deformed": torch.from_numpy(warp(ref, flow))[None]})
    return items


def test_training_learns_the_shift_and_checkpoints(tmp_path):
    task = RegistrationTask(GlobalShift(), name="shift", loss=PhotometricL1(), optimizer=functools.partial(torch.optim.Adam, lr=0.1))
    trainer = L.Trainer(max_steps=60, logger=False, enable_progress_bar=False, default_root_dir=tmp_path, accelerator="cpu")
    trainer.fit(task, train_dataloaders=DataLoader(_shifted_pairs(), batch_size=4, shuffle=True))
    np.testing.assert_allclose(task.net.shift.detach().numpy(), [2.0, -1.5], atol=0.3)
    assert list(tmp_path.rglob("*.ckpt")), "Lightning should have written a checkpoint"


def test_training_without_loss_or_optimizer_is_a_clear_error():
    batch = _shifted_pairs(n=1)[0]
    batch = {k: v[None] for k, v in batch.items()}
    with pytest.raises(RuntimeError, match="training needs a loss"):
        RegistrationTask(GlobalShift(), name="shift").training_step(batch, 0)
    with pytest.raises(RuntimeError, match="no optimizer configured"):
        RegistrationTask(GlobalShift(), name="shift", loss=PhotometricL1()).configure_optimizers()


@pytest.mark.parametrize("steps", [1, 2, 19, 20, 21, 400])
def test_one_cycle_schedules_any_run_length(steps, monkeypatch):
    """A 20-step run with a 5 % warm-up used to divide by zero inside OneCycleLR."""
    scheduler = functools.partial(torch.optim.lr_scheduler.OneCycleLR, max_lr=1e-3, pct_start=0.05, anneal_strategy="linear")
    task = RegistrationTask(GlobalShift(), name="shift", loss=PhotometricL1(),
                            optimizer=functools.partial(torch.optim.AdamW, lr=1e-3), scheduler=scheduler)
    monkeypatch.setattr(RegistrationTask, "trainer", type("T", (), {"estimated_stepping_batches": steps})(), raising=False)
    config = task.configure_optimizers()
    one_cycle = config["lr_scheduler"]["scheduler"]
    for _ in range(steps):
        config["optimizer"].step()
        one_cycle.step()
    assert one_cycle.total_steps == steps and np.isfinite(one_cycle.get_last_lr()[0])


def test_classical_model_is_not_trainable():
    task = RegistrationTask(FarnebackRegistrar(), name="farneback")
    assert not task.net.trainable and task.configure_optimizers() is None


def test_registrar_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"\(B, 1, H, W\)"):
        FarnebackRegistrar()(torch.zeros(1, 3, 32, 32), torch.zeros(1, 3, 32, 32))


def test_checkpoints_record_the_simulator_version_of_their_training_data():
    """on_save_checkpoint: the registrar record always; the phantom version only when the data has one."""
    from types import SimpleNamespace

    from usflow.baselines import DISRegistrar
    from usflow.tasks.registration import RegistrationTask

    task = RegistrationTask(DISRegistrar(), name="dis")
    for generator, expected in (({"name": "usflow.sim", "simulator_version": 2}, 2), ({"name": "scanner"}, None)):
        dataset = SimpleNamespace(info=SimpleNamespace(generator=generator))
        task._trainer = SimpleNamespace(datamodule=SimpleNamespace(dataset=dataset))
        checkpoint = {}
        task.on_save_checkpoint(checkpoint)
        assert checkpoint["registrar"]["target"].endswith("DISRegistrar")
        assert checkpoint.get("simulator_version") == expected
