"""Needle tips through a flow: propagation, the pairs a sparse annotation allows, and the NTE."""

import numpy as np
import pytest
import torch

from usflow.baselines.base import IdentityRegistrar, Registrar
from usflow.eval.needle import needle_tip_errors, propagate_points, tip_pairs


def test_points_move_by_the_flow_at_them():
    flow = np.zeros((32, 32, 2), np.float32)
    flow[..., 0] = np.arange(32)[None, :] * 0.1  # dx grows with x
    flow[..., 1] = -2.0
    moved = propagate_points(np.array([[10.0, 5.0], [20.5, 7.0]]), flow)
    np.testing.assert_allclose(moved, [[11.0, 3.0], [22.55, 5.0]], atol=1e-6)


def test_sparse_tips_give_the_pairs_with_both_ends():
    tips = np.full((12, 2), np.nan)
    tips[[0, 2, 5, 7, 11]] = 1.0
    assert tip_pairs(tips, 5) == [0, 2]
    with pytest.raises(ValueError, match="gap: expected >= 1"):
        tip_pairs(tips, 0)


class _KnownMotion(Registrar):
    """The flow of a scene translating by ``step`` px per frame: from frame t to t + gap, u = gap · step."""

    def __init__(self, step, gap):
        super().__init__()
        self.u = torch.tensor(step, dtype=torch.float32).view(1, 2, 1, 1) * gap
        self.inits = []

    def forward(self, deformed, reference, flow_init=None):
        self.inits.append(flow_init)
        return self.u.expand(deformed.shape[0], 2, *deformed.shape[-2:]).clone()


def test_nte_of_the_true_motion_is_zero_and_identity_is_unregistered():
    n, gap, step = 10, 5, np.array([1.0, 0.5])
    tips = np.array([[20.0, 10.0] + step * t for t in range(n)])
    frames = np.zeros((n, 48, 48), np.uint8)
    exact = needle_tip_errors(frames, tips, _KnownMotion(step, gap), gap=gap)
    assert list(exact["frame"]) == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(exact["nte"], 0, atol=1e-9)
    np.testing.assert_allclose(exact["nte_unregistered"], np.linalg.norm(step * gap))
    none = needle_tip_errors(frames, tips, IdentityRegistrar(), gap=gap)
    np.testing.assert_allclose(none["nte"], none["nte_unregistered"])


def test_warm_start_uses_the_previous_pair():
    n, gap, step = 9, 5, np.array([1.0, 0.0])
    tips = np.array([[20.0, 10.0] + step * t for t in range(n)])
    tips[2] = np.nan  # the pair starting at 2 is missing: pair 3 starts from zero again
    net = _KnownMotion(step, gap)
    needle_tip_errors(np.zeros((n, 48, 48), np.uint8), tips, net, gap=gap, warm_start=True)
    assert [i is None for i in net.inits] == [True, False, True]  # pairs 0, 1, 3
    with pytest.raises(ValueError, match="warm_start: IdentityRegistrar takes no flow_init"):
        needle_tip_errors(np.zeros((n, 48, 48), np.uint8), tips, IdentityRegistrar(), warm_start=True)
