"""The U-RAFT losses equal the thesis equations, computed by hand (thesis Section 4.2.2, Eqs 4.1–4.4).

Each loss of :class:`usflow.losses.registration.UnsupervisedRegistrationLoss` is checked against an
independent computation written here from the equations (only library primitives are shared:
``torch.nn.functional.grid_sample``, ``pytorch_msssim.ms_ssim``, torchvision's ``gaussian_blur``):

* Eq 4.1  ``L_us(I_d, I'_d, u) = β L_ssim(I_d, I'_d) + (1 − β) L_smooth(u)``, ``I'_d = STN(u, I_r)``,
  ``u = g(I_d, I_r)``; STN = backward warp ``I'_d(x) = I_r(x + u(x))`` (usflow.flow convention:
  channel 0 = dx/columns, channel 1 = dy/rows, pixels; bilinear, border padding, align_corners=True).
* Eq 4.2  ``L_ssim = 1 − MS-SSIM`` (pytorch-msssim, data_range 1; at 64 px the window shrinks to 3 px,
  the documented fallback of ``ms_ssim_loss``) and ``L_smooth`` — as *implemented* (smoothness.py):
  ``mean|∂²u/∂x²| + mean|∂²u/∂y²|`` (central second differences, both channels), not the thesis's
  signed ``mean(∂²u/∂x² + ∂²u/∂y²)``.
* Eq 4.3  cyclic: ``+ L_us(I_r, I'_r, u_rd')``, ``u_rd' = g(I_r, I'_d)``, ``I'_r = STN(u_rd', I'_d)``,
  where ``I'_d`` uses the last iteration's flow.
* Eq 4.4  feature-aware cyclic: the same on images times binary SIFT maps (``I_d``, ``I'_d`` × the
  deformed image's map, ``I_r``, ``I'_r`` × the reference's map).
* usflow's additions (not in the thesis): every iteration's flow is scored with RAFT's weights
  ``γ^(N−1−i)`` normalised to sum 1, and ``blur_sigmas`` averages the similarity over blurred copies.

It also checks that no loss reads the ground-truth flow ``batch["flow"]``.
"""

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from pytorch_msssim import ms_ssim
from torch.testing import assert_close
from torchvision.transforms.functional import gaussian_blur

from usflow.data.sift import sift_feature_map
from usflow.losses.registration import UnsupervisedRegistrationLoss

torch.set_num_threads(1)

SIDE, N_ITERS = 64, 3
TOL = dict(rtol=1e-5, atol=1e-6)


# ---------------------------------------------------------------- hand computations of the equations


def hand_warp(image, flow):
    """STN: ``out(x) = image(x + u(x))``, bilinear, border padding (the convention of usflow.flow)."""
    _, _, h, w = flow.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=flow.dtype), torch.arange(w, dtype=flow.dtype), indexing="ij")
    x, y = xs + flow[:, 0], ys + flow[:, 1]
    grid = torch.stack((2 * x / (w - 1) - 1, 2 * y / (h - 1) - 1), dim=-1)  # pixel centres 0, W−1 → −1, 1
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="border", align_corners=True)


def hand_smooth(flow):
    """Implemented L_smooth: mean|u_xx| + mean|u_yy|, second differences along columns / rows."""
    return torch.diff(flow, n=2, dim=-1).abs().mean() + torch.diff(flow, n=2, dim=-2).abs().mean()


def hand_ssim_loss(a, b):
    """L_ssim = 1 − MS-SSIM; pytorch-msssim needs side > (win − 1)·16, so 64 px takes a 3-px window."""
    return 1 - ms_ssim(a, b, data_range=1.0, win_size=3)


def hand_l_us(target, source, flows, mask, *, beta, gamma, sigmas):
    """Eq 4.1 over RAFT iterations: returns (Σ w_i L_ssim, Σ w_i L_smooth, β·sim + (1 − β)·smooth)."""
    n = len(flows)
    weights = [gamma ** (n - 1 - i) for i in range(n)]
    weights = [w / sum(weights) for w in weights]
    scales = [(target, source)] + [(blur(target, s), blur(source, s)) for s in sigmas]
    sim = sum(
        w * sum(hand_ssim_loss(t * mask, hand_warp(s, u) * mask) for t, s in scales) / len(scales)
        for w, u in zip(weights, flows)
    )
    smooth = sum(w * hand_smooth(u) for w, u in zip(weights, flows))
    return sim, smooth, beta * sim + (1 - beta) * smooth


def blur(image, sigma):
    """Gaussian blur of σ px, kernel ±3σ (as usflow.filters.gaussian_smooth documents)."""
    size = 2 * round(3 * sigma) + 1
    return gaussian_blur(image, [size, size], [sigma, sigma])


def hand_loss(kind, g, batch, *, beta=0.85, gamma=0.8, sigmas=()):
    """Eqs 4.1 (us), 4.3 (cyclic), 4.4 (fa_cyclic) with ``g(I_1, I_2)`` → list of iteration flows: the loss's terms."""
    i_d, i_r = batch["deformed"], batch["reference"]
    m_d, m_r = (batch["features_deformed"], batch["features_reference"]) if kind == "fa_cyclic" else (1.0, 1.0)
    u_dr = g(i_d, i_r)
    sim, smooth, l_us = hand_l_us(i_d, i_r, u_dr, m_d, beta=beta, gamma=gamma, sigmas=sigmas)
    out = {"similarity": sim, "smoothness": smooth, "loss": l_us}
    if kind != "us":
        i_d_rec = hand_warp(i_r, u_dr[-1])  # I'_d
        u_rd = g(i_r, i_d_rec)  # u_rd' = g(I_r, I'_d)
        out["cycle"] = hand_l_us(i_r, i_d_rec, u_rd, m_r, beta=beta, gamma=gamma, sigmas=sigmas)[2]
        out["loss"] = l_us + out["cycle"]
    return out


# ---------------------------------------------------------------- a fixed tiny network and a fixed pair


class TinyRegistrar(torch.nn.Module):
    """Deterministic input-dependent "RAFT": a 5×5 conv of (I_d, I_r), iteration i returns (i+1)/N of it.

    Input-dependent, so the cyclic tests also check what the loss feeds the network (I_r, I'_d).
    """

    def __init__(self):
        super().__init__()
        self.conv = torch.nn.Conv2d(2, 2, 5, padding=2)
        g = torch.Generator().manual_seed(7)
        with torch.no_grad():
            self.conv.weight.copy_(0.4 * torch.randn(self.conv.weight.shape, generator=g))
            self.conv.bias.copy_(torch.tensor([0.3, -0.2]))

    def iterations(self, deformed, reference):
        full = 3.0 * torch.tanh(self.conv(torch.cat([deformed, reference], dim=1)))
        return [full * (i + 1) / N_ITERS for i in range(N_ITERS)]


class RecordingDict(dict):
    """A batch that records every key looked up (``[]``, ``in``, ``get``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.read = set()

    def __getitem__(self, key):
        self.read.add(key)
        return super().__getitem__(key)

    def __contains__(self, key):
        self.read.add(key)
        return super().__contains__(key)

    def get(self, key, default=None):
        self.read.add(key)
        return super().get(key, default)


def make_batch():
    """Two 64-px speckle-like references, deformed by a known smooth flow (``batch["flow"]``), SIFT maps."""
    g = torch.Generator().manual_seed(0)
    ref = F.avg_pool2d(torch.rand(2, 1, SIDE, SIDE, generator=g), 5, 1, 2)
    ref = (ref - ref.amin()) / (ref.amax() - ref.amin())
    ys = torch.linspace(0, 1, SIDE)[:, None].expand(SIDE, SIDE)
    gt = torch.stack([1.5 + 2 * ys, -1.0 * ys])[None].repeat(2, 1, 1, 1)  # dx grows with depth, dy compresses
    batch = {"reference": ref, "deformed": hand_warp(ref, gt), "flow": gt}
    for key in ("reference", "deformed"):
        maps = [sift_feature_map(im[0].numpy(), radius=4) for im in batch[key]]
        batch[f"features_{key}"] = torch.from_numpy(np.stack(maps))[:, None]
    return batch


@pytest.fixture(scope="module")
def batch():
    b = make_batch()
    m_d, m_r = b["features_deformed"], b["features_reference"]
    assert 0.2 < float(m_d.mean()) < 0.95 and 0.2 < float(m_r.mean()) < 0.95  # masks neither empty nor full
    assert not torch.equal(m_d, m_r)  # so using the wrong image's map is detectable
    return b


# ---------------------------------------------------------------- tests


def test_hand_warp_follows_the_flow_convention(batch):
    """The hand STN itself: I'(x) = I(x + u); channel 0 shifts columns, channel 1 rows."""
    ref = batch["reference"]
    right, down = torch.zeros(2, 2, SIDE, SIDE), torch.zeros(2, 2, SIDE, SIDE)
    right[:, 0], down[:, 1] = 1.0, 2.0
    assert_close(hand_warp(ref, right)[..., :-1], ref[..., 1:], **TOL)
    assert_close(hand_warp(ref, down)[..., :-2, :], ref[..., 2:, :], **TOL)


CONFIGS = {
    "defaults": dict(),  # β = 0.85, γ = 0.8, no blur
    "reweighted": dict(beta=0.3, gamma=0.5, blur_sigmas=(2.0,)),
}


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("kind", ["us", "cyclic", "fa_cyclic"])
def test_loss_equals_the_hand_computed_equation(batch, kind, config):
    """Eqs 4.1–4.4 with the iteration weights γ^(N−1−i) and β; every returned term, default and non-default."""
    kwargs = CONFIGS[config]
    net = TinyRegistrar()
    with torch.no_grad():
        got = UnsupervisedRegistrationLoss(kind=kind, **kwargs)(net=net, batch=batch)
        want = hand_loss(
            kind, net.iterations, batch,
            beta=kwargs.get("beta", 0.85), gamma=kwargs.get("gamma", 0.8), sigmas=kwargs.get("blur_sigmas", ()),
        )
    assert set(got) == set(want)  # "cycle" exactly for the cyclic losses
    for key in want:
        assert_close(got[key], torch.as_tensor(want[key], dtype=got[key].dtype), **TOL, msg=lambda m: f"{key}: {m}")
    assert float(want["loss"]) > 0.01  # not a degenerate (perfectly registered) pair


def test_plain_registrar_counts_as_one_iteration(batch):
    """A net without ``iterations`` is called as ``net(I_d, I_r)``: Eq 4.3 with a single flow, γ irrelevant."""
    tiny = TinyRegistrar()

    def plain(deformed, reference):  # a registrar without `iterations`
        return tiny.iterations(deformed, reference)[-1]

    with torch.no_grad():
        got = UnsupervisedRegistrationLoss(kind="cyclic", gamma=0.3)(net=plain, batch=batch)
        want = hand_loss("cyclic", lambda d, r: [plain(d, r)], batch, gamma=0.3)
    for key in want:
        assert_close(got[key], want[key], **TOL)


@pytest.mark.parametrize("kind", ["us", "cyclic", "fa_cyclic"])
def test_losses_never_read_the_ground_truth_flow(batch, kind):
    """Unsupervised: random batch["flow"], or none at all, gives exactly the same terms; "flow" is never looked up."""
    loss, net = UnsupervisedRegistrationLoss(kind=kind, beta=0.6), TinyRegistrar()
    g = torch.Generator().manual_seed(1)
    random_gt = dict(batch, flow=10 * torch.randn(batch["flow"].shape, generator=g))
    no_gt = RecordingDict({k: v for k, v in batch.items() if k != "flow"})
    with torch.no_grad():
        terms = [loss(net=net, batch=b) for b in (batch, random_gt, no_gt)]
        other_pair = loss(net=net, batch=dict(batch, deformed=batch["reference"]))
    for key in terms[0]:
        assert torch.equal(terms[0][key], terms[1][key]) and torch.equal(terms[0][key], terms[2][key]), key
    expected_keys = {"deformed", "reference"} | ({"features_deformed", "features_reference"} if kind == "fa_cyclic" else set())
    assert no_gt.read == expected_keys
    # the equality above is not vacuous: the loss does depend on the images
    assert abs(float(other_pair["loss"]) - float(terms[0]["loss"])) > 1e-3


def test_self_supervision_terms_never_read_the_ground_truth_flow(batch):
    """The known-motion and teacher terms read their own pseudo-labels, never batch["flow"]."""
    loss, net = UnsupervisedRegistrationLoss(known_motion_weight=0.3, teacher_weight=0.4), TinyRegistrar()
    g = torch.Generator().manual_seed(2)
    extra = {
        "known_reference": batch["reference"], "known_deformed": batch["deformed"].flip(-1),
        "known_flow": torch.randn(batch["flow"].shape, generator=g), "known_valid": torch.ones_like(batch["flow"][:, 0], dtype=torch.bool),
        "teacher_flow": torch.randn(batch["flow"].shape, generator=g), "teacher_valid": torch.rand(batch["flow"][:, 0].shape, generator=g) > 0.3,
    }
    no_gt = RecordingDict({**{k: v for k, v in batch.items() if k != "flow"}, **extra})
    with torch.no_grad():
        with_gt = loss(net=net, batch={**batch, **extra, "flow": 10 * torch.randn(batch["flow"].shape, generator=g)})
        without = loss(net=net, batch=no_gt)
    for key in ("loss", "known_motion", "teacher"):
        assert torch.equal(with_gt[key], without[key]), key
    assert no_gt.read == {"deformed", "reference", *extra}
