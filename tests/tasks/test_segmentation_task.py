"""SegmentationTask through Lightning: training, validation logging and its TensorBoard panel, test results by
force bin, the checkpoint record, and its errors."""

import functools

import lightning as L
import pytest
import torch
from lightning.pytorch.loggers import TensorBoardLogger
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.data import DataLoader

from usflow.models.unet import VesselSegmenter
from usflow.tasks.segmentation import SegmentationTask

FORCES = (2.0, 10.0, 16.0, 21.0, 30.0)  # one frame per force bin and one (30 N) in none


def _items(n: int = 10, size: int = 32) -> list[dict]:
    """SegmentationDataset-like items: a bright vein disk and a darker artery disk on noise."""
    g = torch.Generator().manual_seed(0)
    yy, xx = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    items = []
    for i in range(n):
        cy, cx = 10 + int(torch.randint(0, 12, (1,), generator=g)), 10
        mask = torch.zeros(size, size, dtype=torch.long)
        mask[(yy - cy) ** 2 + (xx - cx) ** 2 < 25] = 1
        mask[(yy - 16) ** 2 + (xx - 24) ** 2 < 16] = 2
        image = 0.2 * torch.rand(1, size, size, generator=g) + 0.6 * (mask == 1) + 0.3 * (mask == 2)
        items.append({"image": image, "mask": mask, "force": torch.tensor(FORCES[i % len(FORCES)]),
                      "sequence": f"seq_{i // 5}"})
    return items


def _task(mode: str = "classes") -> SegmentationTask:
    return SegmentationTask(VesselSegmenter(mode=mode, channels=(8, 16), num_res_units=1),
                            optimizer=functools.partial(torch.optim.Adam, lr=1e-2))


def _trainer(tmp_path, **kwargs) -> L.Trainer:
    return L.Trainer(accelerator="cpu", enable_progress_bar=False, enable_model_summary=False,
                     default_root_dir=tmp_path, **{"logger": False, "enable_checkpointing": False, **kwargs})


def test_training_logs_the_loss_parts_and_validation_draws_its_panel(tmp_path):
    task = _task()
    trainer = _trainer(tmp_path, max_steps=6, logger=TensorBoardLogger(tmp_path, name="tb"), log_every_n_steps=1,
                       num_sanity_val_steps=1)
    loader = DataLoader(_items(), batch_size=4)
    trainer.fit(task, train_dataloaders=DataLoader(_items(), batch_size=4, shuffle=True), val_dataloaders=loader)
    metrics = trainer.callback_metrics
    logged = {"train/loss", "train/dice", "train/ce", "val/loss", "val/dice", "val/iou_vein", "val/iou_artery"}
    assert logged <= set(metrics)
    assert 0.0 <= metrics["val/vessel_iou"] <= 1.0
    events = EventAccumulator(str(trainer.logger.log_dir), size_guidance={"images": 0}).Reload()
    panels = events.Images("val/input_truth_prediction")
    assert len(panels) == trainer.current_epoch  # one per validation, none from the sanity check
    assert (panels[0].width, panels[0].height) == (3 * 32, 4 * 32)  # input | truth | prediction, 4 rows


def test_test_results_hold_every_image_and_its_force_bin(tmp_path):
    task = _task()
    trainer = _trainer(tmp_path, max_steps=2)
    trainer.fit(task, train_dataloaders=DataLoader(_items(), batch_size=4))
    trainer.test(task, dataloaders=DataLoader(_items(), batch_size=4), verbose=False)
    results = task.test_results
    assert set(results) == {"all", "2–6 N", "8–12 N", "14–18 N", "20–22 N"}
    assert len(results["all"]["vessel_iou"]) == 10 and results["all"]["sequence"][:2] == ["seq_0", "seq_0"]
    assert results["8–12 N"]["force"] == [10.0, 10.0] and len(results["8–12 N"]["iou_artery"]) == 2
    assert all(0.0 <= v <= 1.0 for v in results["all"]["vessel_iou"] + results["all"]["iou_vein"])
    assert "test/all/vessel_iou" in trainer.callback_metrics


def test_a_vessel_net_is_scored_without_vein_and_artery(tmp_path):
    task = _task("vessel")
    trainer = _trainer(tmp_path)
    trainer.validate(task, dataloaders=DataLoader(_items(4), batch_size=4), verbose=False)
    assert "val/vessel_iou" in trainer.callback_metrics and "val/iou_vein" not in trainer.callback_metrics


def test_checkpoints_record_how_to_rebuild_the_net():
    task = _task("vessel")
    checkpoint = {}
    task.on_save_checkpoint(checkpoint)
    assert checkpoint["segmenter"] == {"target": "usflow.models.unet.VesselSegmenter", "kwargs": task.net.config,
                                      "image_size": None}  # no trainer: no datamodule size to record


def test_a_net_of_another_kind_or_no_optimizer_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="net: expected a VesselSegmenter"):
        SegmentationTask(torch.nn.Conv2d(1, 3, 1))
    task = SegmentationTask(VesselSegmenter(channels=(8, 16)))
    with pytest.raises(RuntimeError, match="needs an optimizer"):
        _trainer(tmp_path, max_steps=1).fit(task, train_dataloaders=DataLoader(_items(4), batch_size=4))
