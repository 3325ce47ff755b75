"""The inverse-consistent registrar: a registrar run both ways, its two answers averaged."""

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from tests.conftest import save_registrar, smooth_field
from usflow.baselines import DISRegistrar
from usflow.baselines.base import Registrar
from usflow.eval.metrics import end_point_error
from usflow.flow import compose, flow_to_torch, warp
from usflow.inverse_consistent import InverseConsistent
from usflow.models.raft import RAFTRegistrar
from usflow.registration import load_registrar


class _Directional(Registrar):
    """Constant flows that ignore the images: ``towards`` when the deformed frame is the brighter one, ``back``
    otherwise (a registrar whose two directions disagree), plus a fixed ``template`` either way."""

    def __init__(self, towards, back, template=None):
        super().__init__()
        self.towards, self.back, self.template = torch.tensor(towards), torch.tensor(back), template
        self.calls = 0

    def forward(self, deformed, reference):
        self.calls += 1
        brighter = (deformed.mean(dim=(1, 2, 3)) > reference.mean(dim=(1, 2, 3)))[:, None]
        flow = torch.where(brighter, self.towards, self.back)[:, :, None, None].expand(-1, -1, *deformed.shape[-2:])
        return flow if self.template is None else flow + self.template


def _frames(size=64, seed=0):
    rng = np.random.default_rng(seed)
    dark = torch.from_numpy(rng.uniform(0.0, 0.5, (1, 1, size, size)).astype(np.float32))
    return dark + 0.3, dark  # a brighter frame, a darker one


def test_it_averages_the_flow_with_the_swapped_pairs_flow():
    bright, dark = _frames()
    inner = _Directional(towards=[1.0, 0.0], back=[0.5, 0.5])
    flow = InverseConsistent(registrar=inner)(bright, dark)
    # u = (1, 0), v = (0.5, 0.5): (u − v) / 2 = (0.25, −0.25), from both directions in one call
    assert torch.allclose(flow, torch.tensor([0.25, -0.25])[None, :, None, None].expand_as(flow))
    assert inner.calls == 1
    swapped = InverseConsistent(registrar=inner)(dark, bright)
    assert torch.allclose(compose(swapped, flow), torch.zeros_like(flow), atol=1e-6)  # each undoes the other


def test_a_template_reported_whatever_the_images_cancels():
    _, frame = _frames(seed=1)
    template = torch.tensor([1.5, -0.75])[None, :, None, None].expand(1, 2, 64, 64)
    inner = _Directional(towards=[0.0, 0.0], back=[0.0, 0.0], template=template)
    assert inner(frame, frame).abs().mean() > 1.0  # the registrar alone reports motion between identical frames
    assert torch.equal(InverseConsistent(registrar=inner)(frame, frame), torch.zeros(1, 2, 64, 64))


def test_it_keeps_a_consistent_registrars_answer_on_a_known_warp():
    rng = np.random.default_rng(2)
    reference = gaussian_filter(rng.random((96, 96)), 1.2).astype(np.float32)
    reference = (reference - reference.min()) / np.ptp(reference)
    truth = smooth_field(96, rng, amplitude=2.5)
    deformed, fixed = (torch.from_numpy(a)[None, None] for a in (warp(reference, truth), reference))
    inner = torch.zeros(1, 96, 96, dtype=torch.bool)
    inner[:, 8:-8, 8:-8] = True
    dis, gt = DISRegistrar(finest_scale=0), flow_to_torch(truth)[None]
    alone = float(end_point_error(dis(deformed, fixed), gt, inner))
    both_ways = float(end_point_error(InverseConsistent(registrar=dis)(deformed, fixed), gt, inner))
    assert both_ways < 0.5 and both_ways < alone + 0.05


def test_a_saved_inverse_consistent_network_rebuilds_and_gives_the_same_flow(tmp_path):
    torch.manual_seed(0)
    net = InverseConsistent(registrar=RAFTRegistrar(num_iters=1)).eval()
    rebuilt = load_registrar(save_registrar(net, tmp_path / "ic.pt"))
    assert isinstance(rebuilt, InverseConsistent) and isinstance(rebuilt.registrar, RAFTRegistrar)
    bright, dark = _frames(size=128, seed=3)
    with torch.no_grad():
        assert torch.equal(rebuilt(bright, dark), net(bright, dark))


def test_a_registrar_taking_conditions_or_a_bad_record_is_refused_in_one_line():
    class _Forced(_Directional):
        conditions = ("force_reference", "force_deformed")

    with pytest.raises(ValueError, match="registers images alone"):
        InverseConsistent(registrar=_Forced([0.0, 0.0], [0.0, 0.0]))
    with pytest.raises(ValueError, match="no registrar class"):
        InverseConsistent(registrar={"target": "usflow.nothing.Here"})
