"""The registration pipeline: stages chained through their warm starts, recorded and rebuilt."""

import numpy as np
import pytest
import torch

from tests.conftest import save_registrar, smooth_field
from usflow.baselines import DISRegistrar, IdentityRegistrar, VariationalRefinementRegistrar
from usflow.flow import warp
from usflow.pipeline import Pipeline
from usflow.registration import load_registrar


def _pair(size=96, seed=0):
    rng = np.random.default_rng(seed)
    from scipy.ndimage import gaussian_filter

    reference = gaussian_filter(rng.random((size, size)), 1.2)
    reference = (reference - reference.min()) / np.ptp(reference)
    flow = smooth_field(size, rng, amplitude=2.5)
    deformed = warp(reference.astype(np.float32), flow)
    as_t = lambda a: torch.from_numpy(np.asarray(a, np.float32))[None, None]  # noqa: E731
    return as_t(deformed), as_t(reference), torch.from_numpy(flow).permute(2, 0, 1)[None]


def test_each_stage_starts_from_the_previous_flow():
    deformed, reference, _ = _pair()
    dis, refine = DISRegistrar(finest_scale=0), VariationalRefinementRegistrar(alpha=12.0)
    chained = Pipeline(stages=[dis, refine])(deformed, reference)
    by_hand = refine(deformed, reference, flow_init=dis(deformed, reference))
    assert torch.equal(chained, by_hand)
    assert not torch.equal(chained, dis(deformed, reference))


def test_a_chain_lowers_the_error_of_its_first_stage():
    deformed, reference, truth = _pair(seed=1)
    first = DISRegistrar(preset="ultrafast")
    chain = Pipeline(stages=[first, DISRegistrar(finest_scale=0), VariationalRefinementRegistrar(alpha=10.0)])
    err = lambda f: float(torch.linalg.vector_norm(f - truth, dim=1).mean())  # noqa: E731
    assert err(chain(deformed, reference)) < err(first(deformed, reference))


def test_records_rebuild_the_same_pipeline(tmp_path):
    deformed, reference, _ = _pair(seed=2)
    chain = Pipeline(stages=[DISRegistrar(variational_alpha=40.0), VariationalRefinementRegistrar(alpha=12.0, gamma=0.0)])
    assert chain.config["stages"][0]["kwargs"]["variational_alpha"] == 40.0
    rebuilt = load_registrar(save_registrar(chain, tmp_path / "chain.pt"))
    assert isinstance(rebuilt, Pipeline)
    assert torch.equal(rebuilt(deformed, reference), chain(deformed, reference))


@pytest.mark.parametrize(
    "stages, message",
    [([], "non-empty list"), ({"target": "x"}, "non-empty list"), ([{"kwargs": {}}], "record"),
     ([{"target": "usflow.flow.warp"}], "not a Registrar"), ([{"target": "usflow.nothing.Here"}], "no registrar class")],
)
def test_bad_stages_are_refused_in_one_line(stages, message):
    with pytest.raises(ValueError, match=message):
        Pipeline(stages=stages)


def test_an_identity_first_stage_gives_the_next_stage_zero():
    deformed, reference, _ = _pair(seed=3)
    out = Pipeline(stages=[IdentityRegistrar(), VariationalRefinementRegistrar()])(deformed, reference)
    assert torch.equal(out, VariationalRefinementRegistrar()(deformed, reference))
