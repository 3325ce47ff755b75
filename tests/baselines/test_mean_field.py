"""The image-blind prior: the mean training ground-truth flow at the nearest force, and nothing from the images."""

import numpy as np
import pytest
import torch

from tests.conftest import TINY_FORCES, TINY_SIZE, save_registrar
from usflow.baselines import MeanFieldPrior
from usflow.data.datasets import ForcePairDataset, PairSpec
from usflow.data.format import DatasetInfo, read_dataset, write_dataset_info, write_sequence
from usflow.flow import flow_to_torch
from usflow.registration import load_registrar
from usflow.tasks.registration import RegistrationTask

TRAIN_SPEC = PairSpec(reference_force_n=2.0, deformed_force_n=(3.0, 12.0))


@pytest.fixture
def train_split(tiny_dataset):
    return read_dataset(tiny_dataset).split("train")


@pytest.fixture
def prior(train_split):
    return MeanFieldPrior.fit(ForcePairDataset(train_split, TRAIN_SPEC))


def _images(b, seed=0):
    return torch.from_numpy(np.random.default_rng(seed).random((b, 1, TINY_SIZE, TINY_SIZE), dtype=np.float32))


def _call(prior, force_deformed, force_reference=2.0, images=None):
    images = _images(len(force_deformed)) if images is None else images
    return prior(images, images, force_reference=torch.full((len(images),), force_reference),
                 force_deformed=torch.tensor(force_deformed, dtype=torch.float32))


def test_a_pair_gets_the_mean_training_flow_at_its_force(prior, train_split):
    # the reference frame (2 N) has zero flow, so the truth of the 2 N → F pair is frame F's stored flow
    by_hand = {f: np.mean([seq.load_flow(TINY_FORCES.index(f)) for seq in train_split], axis=0) for f in (4.0, 10.0)}
    flow = _call(prior, [10.0, 4.0])
    assert flow.shape == (2, 2, TINY_SIZE, TINY_SIZE) and flow.dtype == torch.float32
    torch.testing.assert_close(flow[0], flow_to_torch(by_hand[10.0]), atol=1e-6, rtol=0)
    torch.testing.assert_close(flow[1], flow_to_torch(by_hand[4.0]), atol=1e-6, rtol=0)
    assert flow.abs().amax() > 0.5  # a real template, not zero


def test_forces_between_the_stored_ones_take_the_nearest(prior):
    torch.testing.assert_close(prior.forces, torch.tensor([4.0, 6.0, 8.0, 10.0, 12.0]))
    flows = _call(prior, [10.9, 11.1, 3.0, 30.0])
    expected = prior.mean_flows[torch.tensor([3, 4, 0, 4])]
    assert torch.equal(flows, expected)


def test_the_prior_is_image_blind(prior):
    same = torch.full((2, 1, TINY_SIZE, TINY_SIZE), 0.5)
    at_two_forces = _call(prior, [6.0, 10.0], images=same)
    assert not torch.allclose(at_two_forces[0], at_two_forces[1])
    one_force = torch.cat([_call(prior, [8.0], images=_images(1, seed=s)) for s in (1, 2)])
    assert torch.equal(one_force[0], one_force[1])


FITTED = dict(size=TINY_SIZE, flow_init=None, force_reference=2.0, force_deformed=[8.0, 8.0])  # two pairs it serves


@pytest.mark.parametrize(
    "change, message",
    [({"force_reference": 5.0}, r"force_reference: MeanFieldPrior was fitted on pairs from 2 N \(±1 N\), got 5 N"),
     ({"size": 32}, "deformed: MeanFieldPrior was fitted on 64x64 images, got 32x32"),
     ({"force_deformed": [8.0, 8.0, 8.0]}, r"force_deformed: expected one force per pair, shape \(2,\)"),
     ({"flow_init": torch.zeros(2, 2, TINY_SIZE, TINY_SIZE)}, "flow_init: MeanFieldPrior is image-blind")],
)
def test_pairs_it_was_not_fitted_for_are_refused(prior, change, message):
    args = {**FITTED, **change}
    images = _images(2)[..., : args["size"], : args["size"]]
    with pytest.raises(ValueError, match=message):
        prior(images, images, args["flow_init"], force_reference=args["force_reference"],
              force_deformed=torch.tensor(args["force_deformed"]))


def test_a_batch_without_the_forces_is_a_one_line_error(prior, tiny_dataset):
    item = ForcePairDataset(read_dataset(tiny_dataset).split("test"), PairSpec(2.0, 10.0))[0]
    batch = {k: v[None] for k, v in item.items() if k not in ("force_deformed", "sequence")}
    with pytest.raises(ValueError, match=r"batch: model 'mean_field' \(MeanFieldPrior\) needs 'force_deformed'"):
        RegistrationTask(prior, name="mean_field").register(batch)


def test_fitting_needs_ground_truth_flows(tmp_path, train_split):
    root = tmp_path / "no_flows"
    write_dataset_info(root, DatasetInfo(image_size=(TINY_SIZE, TINY_SIZE), pixel_spacing_mm=0.2, generator={}))
    seq = train_split[0]
    images = [(seq.load_image(i) * 255).round().astype(np.uint8) for i in range(len(seq))]
    write_sequence(root / "train" / "seq_00", images, TINY_FORCES)  # no flows
    without = ForcePairDataset(read_dataset(root).split("train"), TRAIN_SPEC)
    with pytest.raises(ValueError, match="dataset: MeanFieldPrior.fit needs ground-truth flows"):
        MeanFieldPrior.fit(without)


def test_fitting_needs_one_reference_force(train_split):
    any_two = ForcePairDataset(train_split, PairSpec(reference_force_n=(2.0, 12.0), deformed_force_n=(2.0, 12.0)))
    with pytest.raises(ValueError, match=r"MeanFieldPrior.fit needs pairs from one reference force, got a range \[2.0, 12.0\] N"):
        MeanFieldPrior.fit(any_two)


def test_a_weights_file_rebuilds_the_same_prior(prior, tmp_path):
    rebuilt = load_registrar(save_registrar(prior, tmp_path / "mean_field.pt"))
    assert isinstance(rebuilt, MeanFieldPrior) and rebuilt.config == prior.config
    assert torch.equal(_call(rebuilt, [5.0, 12.0]), _call(prior, [5.0, 12.0]))
    assert not rebuilt.trainable
