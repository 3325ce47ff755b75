"""The unsupervised selection criterion on pairs whose true flow and its inverse are known."""

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.baselines.base import IdentityRegistrar
from usflow.eval.criteria import (
    LAMBDA_FB,
    LAMBDA_FOLD,
    forward_backward_error,
    score_registrar,
    selection_terms,
)
from usflow.flow import flow_to_torch, relative_flow, warp

from ..conftest import smooth_field

SIZE = 64


@pytest.fixture(scope="module")
def warped_pair():
    """A textured reference, a smooth warp ``u`` (≤ 3 px), the deformed image warp(reference, u) and u's inverse."""
    rng = np.random.default_rng(3)
    reference = gaussian_filter(rng.random((SIZE, SIZE)), 1.5).astype(np.float32)
    reference = (reference - reference.min()) / np.ptp(reference)
    u = smooth_field(SIZE, rng, amplitude=3.0)
    inverse = relative_flow(u, np.zeros_like(u), n_iter=60)  # v(x) + u(x + v(x)) = 0, so v inverts u
    batch = lambda a: torch.from_numpy(np.ascontiguousarray(a))[None, None]  # noqa: E731
    return batch(reference), batch(warp(reference, u)), flow_to_torch(u)[None], flow_to_torch(inverse)[None]


def test_zero_flow_scores_zero():
    reference, deformed = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32)
    terms = score_registrar(IdentityRegistrar(), [{"reference": reference, "deformed": deformed}])
    assert terms["photometric_gain"] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert terms["fb_error_px"] == [0.0, 0.0] and terms["folding_pct"] == [0.0, 0.0]
    assert terms["selection_score"] == pytest.approx([0.0, 0.0], abs=1e-6)


def test_a_flow_and_its_exact_inverse_are_consistent(warped_pair):
    _, _, u, inverse = warped_pair
    assert float(forward_backward_error(u, inverse)) < 0.02
    assert float(forward_backward_error(u, u)) > 1.0  # the same flow both ways goes twice as far
    with pytest.raises(ValueError, match=r"forward, backward: expected two flows \(B, 2, H, W\) of one shape"):
        forward_backward_error(u, inverse[:, :, :32])


def test_the_true_flow_scores_above_zero_and_wrong_flows(warped_pair):
    reference, deformed, u, inverse = warped_pair

    def score(forward, backward):
        return float(selection_terms(reference, deformed, forward, backward)["selection_score"])

    zero = torch.zeros_like(u)
    true = score(u, inverse)
    assert true > score(zero, zero) + 0.2
    assert true > score(u.flip(1), inverse.flip(1))  # dx and dy swapped: nearly consistent both ways, the wrong warp
    assert true > score(u, torch.zeros_like(u))  # the right warp with a backward registration that disagrees


def test_score_is_gain_minus_weighted_fb_error_and_folding(warped_pair):
    reference, deformed, u, _ = warped_pair
    folding = torch.randn(u.shape, generator=torch.Generator().manual_seed(0))  # white noise: folds often
    terms = selection_terms(reference, deformed, folding, u)
    assert float(terms["folding_pct"]) > 0 and float(terms["fb_error_px"]) > 0
    expected = terms["photometric_gain"] - LAMBDA_FB * terms["fb_error_px"] - LAMBDA_FOLD * terms["folding_pct"]
    assert torch.allclose(terms["selection_score"], expected)
    with pytest.raises(ValueError, match=r"reference, deformed: expected two images \(B, 1, H, W\) of one shape"):
        selection_terms(reference, deformed[..., :32], u, u)


def test_given_forward_flows_are_scored_as_if_computed():
    """score_registrar reuses the pair's flows when the caller already has them (the tuner's metrics pass)."""
    from usflow.baselines import DISRegistrar

    rng = np.random.default_rng(3)
    reference = torch.from_numpy(rng.random((1, 1, 64, 64), dtype=np.float32))
    deformed = torch.roll(reference, shifts=2, dims=-1)
    dis, pairs = DISRegistrar(finest_scale=0), [{"reference": reference, "deformed": deformed}]
    computed = score_registrar(dis, pairs)
    assert score_registrar(dis, pairs, forward_flows=[dis(deformed, reference)]) == computed
    with pytest.raises(ValueError, match="forward_flows"):
        score_registrar(dis, pairs, forward_flows=[])
