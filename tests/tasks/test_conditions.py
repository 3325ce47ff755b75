"""RegistrationTask passes a net the batch entries its ``conditions`` name (the pair's forces), and only those."""

import lightning as L
import pytest

from usflow.baselines import FarnebackRegistrar
from usflow.baselines.base import Registrar
from usflow.data.datamodules import RegistrationDataModule
from usflow.tasks.registration import RegistrationTask


class ForceRecorder(Registrar):
    """Zero flow; remembers the forces it was given."""

    conditions = ("force_reference", "force_deformed")

    def __init__(self):
        super().__init__()
        self.seen = []

    def forward(self, deformed, reference, *, force_reference, force_deformed):
        self.seen.append((force_reference.tolist(), force_deformed.tolist()))
        return deformed.new_zeros((len(deformed), 2, *deformed.shape[-2:]))


def _datamodule(root):
    tests = {"to_10N": {"deformed_force_n": 10.0}, "to_12N": {"deformed_force_n": 12.0}}
    return RegistrationDataModule(str(root), val_pairs={"deformed_force_n": 8.0}, test_pair_sets=tests)


def _trainer(tmp_path):
    return L.Trainer(accelerator="cpu", logger=False, enable_progress_bar=False, enable_model_summary=False,
                     default_root_dir=tmp_path)


def test_validation_and_test_pass_the_forces(tiny_dataset, tmp_path):
    task = RegistrationTask(ForceRecorder(), name="recorder")
    trainer = _trainer(tmp_path)
    trainer.validate(task, datamodule=_datamodule(tiny_dataset), verbose=False)
    assert task.net.seen == [([2.0], [8.0])]  # one val sequence: its 2 N → 8 N pair
    task.net.seen.clear()
    trainer.test(task, datamodule=_datamodule(tiny_dataset), verbose=False)
    assert task.net.seen == [([2.0], [10.0]), ([2.0], [12.0])]
    assert set(task.test_results) == {"to_10N", "to_12N"}


def test_a_net_without_conditions_gets_the_images_only(tiny_dataset):
    batch = next(iter(_datamodule(tiny_dataset).val_dataloader()))
    task = RegistrationTask(FarnebackRegistrar(), name="farneback")
    assert task.net.conditions == () and task.register(batch).shape == (1, 2, 64, 64)


def test_a_missing_condition_names_the_key_and_the_method(tiny_dataset):
    batch = next(iter(_datamodule(tiny_dataset).val_dataloader()))
    del batch["force_reference"]
    with pytest.raises(ValueError, match=r"batch: model 'recorder' \(ForceRecorder\) needs 'force_reference'"):
        RegistrationTask(ForceRecorder(), name="recorder").validation_step(batch, 0)
    with pytest.raises(ValueError, match="needs 'force_reference'"):
        RegistrationTask(ForceRecorder(), name="recorder").test_step(batch, 0)
