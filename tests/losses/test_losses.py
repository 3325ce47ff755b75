"""U-RAFT's losses: similarity fallback, smoothness sign, and each loss decreasing on a tiny batch."""

import numpy as np
import pytest
import torch

from usflow.data.sift import sift_feature_map
from usflow.flow import warp
from usflow.losses.registration import UnsupervisedRegistrationLoss
from usflow.losses.similarity import ms_ssim_loss, ms_ssim_window
from usflow.losses.supervised import SupervisedFlowLoss
from usflow.losses.smoothness import second_order_smoothness
from usflow.models.raft import RAFTRegistrar


def test_ms_ssim_window_fallback():
    assert ms_ssim_window(256) == 11 and ms_ssim_window(128) == 7 and ms_ssim_window(64) == 3
    assert ms_ssim_window(32) is None
    a = torch.rand(2, 1, 32, 32)
    assert float(ms_ssim_loss(a, a)) == pytest.approx(0.0, abs=1e-5)
    assert float(ms_ssim_loss(a, torch.rand(2, 1, 32, 32))) > 0.5


def test_smoothness_is_non_negative_and_zero_for_affine():
    h = w = 16
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    affine = torch.stack([0.1 * xs + 2, -0.2 * ys + 0.05 * xs])[None]
    assert float(second_order_smoothness(affine)) == pytest.approx(0.0, abs=1e-5)
    # a harmonic bend (u = x² − y²): the thesis's signed formula gives 0, the penalty does not
    bend = torch.stack([(xs**2 - ys**2) / 50, torch.zeros(h, w)])[None]
    assert float(second_order_smoothness(bend)) > 0.01


def test_sift_map_marks_keypoints():
    rng = np.random.default_rng(0)
    img = np.zeros((96, 96), np.uint8)
    img[30:60, 30:60] = 200  # one bright square: corners are keypoints
    img = (img + rng.integers(0, 10, img.shape)).astype(np.uint8)
    fmap = sift_feature_map(img, radius=5)
    assert fmap.dtype == np.float32 and set(np.unique(fmap)) <= {0.0, 1.0}
    assert fmap[25:65, 25:65].sum() > 0 and fmap[80:, :20].sum() == 0
    assert not sift_feature_map(np.zeros((64, 64), np.uint8)).any()


def _tiny_batch(kind):
    torch.manual_seed(0)
    ref = torch.nn.functional.avg_pool2d(torch.rand(2, 1, 64, 64), 5, 1, 2)
    ref = (ref - ref.amin()) / (ref.amax() - ref.amin())
    gt = torch.zeros(2, 2, 64, 64)
    gt[:, 0], gt[:, 1] = 1.5, -1.0
    batch = {"reference": ref, "deformed": warp(ref, gt)}
    if kind == "fa_cyclic":
        for key in ("reference", "deformed"):
            batch[f"features_{key}"] = torch.stack(
                [torch.from_numpy(sift_feature_map(im[0].numpy(), radius=6))[None] for im in batch[key]]
            )
    return batch


def _train_a_few_steps(loss_fn, batch, *, lr, steps=8):
    """Adam on a fresh 2-iteration RAFT: the loss of each step, and the last step's terms."""
    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=2)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        terms = loss_fn(net=net, batch=batch)
        opt.zero_grad()
        terms["loss"].backward()
        opt.step()
        losses.append(float(terms["loss"].detach()))
    return losses, terms


@pytest.mark.parametrize("kind", ["us", "cyclic", "fa_cyclic"])
def test_each_loss_decreases_over_a_few_steps(kind):
    losses, terms = _train_a_few_steps(UnsupervisedRegistrationLoss(kind=kind, beta=0.85), _tiny_batch(kind), lr=5e-5)
    assert ("cycle" in terms) == (kind != "us")
    assert np.mean(losses[-3:]) < 0.7 * losses[0]


def test_loss_arguments_and_missing_features():
    with pytest.raises(ValueError, match="kind"):
        UnsupervisedRegistrationLoss(kind="ssd")
    with pytest.raises(ValueError, match="beta"):
        UnsupervisedRegistrationLoss(beta=1.5)
    with pytest.raises(KeyError, match="data.feature_radius"):
        UnsupervisedRegistrationLoss(kind="fa_cyclic")(net=RAFTRegistrar(num_iters=1), batch=_tiny_batch("us"))


def test_blurred_scales_widen_the_capture_range():
    """At a 6 px misregistration (beyond a 2–3 px speckle grain) the blurred scales still see the way back."""
    torch.manual_seed(0)
    ref = torch.rand(1, 1, 96, 96)  # speckle-like: no structure beyond a pixel
    true = torch.zeros(1, 2, 96, 96)
    true[:, 0] = 6.0
    batch = {"reference": ref, "deformed": warp(ref, true)}

    class Fixed(torch.nn.Module):
        def __init__(self, dx):
            super().__init__()
            self.flow = torch.zeros(1, 2, 96, 96)
            self.flow[:, 0] = dx
            self.flow.requires_grad_(True)

        def forward(self, deformed, reference):
            return self.flow

    def gradient_x(sigmas):
        net = Fixed(2.0)  # 4 px short of the truth
        UnsupervisedRegistrationLoss(kind="us", beta=1.0, blur_sigmas=sigmas)(net=net, batch=batch)["loss"].backward()
        return float(net.flow.grad[:, 0].sum())

    assert gradient_x((3.0, 6.0)) < 0  # descending increases dx toward the true 6 px
    assert abs(gradient_x((3.0, 6.0))) > 3 * abs(gradient_x(()))
    with pytest.raises(ValueError, match="blur_sigmas"):
        UnsupervisedRegistrationLoss(blur_sigmas=(0.0,))


def test_supervised_loss_decreases_and_masks_invalid_pixels():
    batch = _tiny_batch("us")
    batch["flow"] = torch.zeros(2, 2, 64, 64)
    batch["flow"][:, 0], batch["flow"][:, 1] = 1.5, -1.0
    losses, _ = _train_a_few_steps(SupervisedFlowLoss(gamma=0.8), batch, lr=1e-4, steps=10)
    zero_flow_loss = 1.5 + 1.0  # L1 of the true shift
    assert min(losses[-3:]) < 0.5 * zero_flow_loss  # (per-step values oscillate; the level drops)
    # pixels outside `valid` do not count: a wrong flow there changes nothing
    fixed = lambda flow: type("Fixed", (), {"iterations": lambda self, d, r: [flow]})()  # noqa: E731
    valid = torch.zeros(2, 64, 64, dtype=torch.bool)
    valid[:, :, :32] = True
    wrong = batch["flow"].clone()
    wrong[..., 32:] += 10.0
    masked = SupervisedFlowLoss()(net=fixed(wrong), batch={**batch, "valid": valid})
    assert float(masked["loss"]) == pytest.approx(0.0, abs=1e-6) and float(masked["epe"]) == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(KeyError, match="ground-truth 'flow'"):
        SupervisedFlowLoss()(net=RAFTRegistrar(num_iters=1), batch=_tiny_batch("us"))
    with pytest.raises(ValueError, match="gamma"):
        SupervisedFlowLoss(gamma=0.0)


class Fixed(torch.nn.Module):
    """Two iterations: zero flow, then 1 px in both components."""

    def iterations(self, deformed, reference):
        return [torch.zeros(deformed.shape[0], 2, *deformed.shape[-2:]), deformed.new_ones(deformed.shape[0], 2, *deformed.shape[-2:])]


def test_known_motion_term_scores_the_network_on_the_known_pair():
    """known_motion_weight adds RAFT's sequence L1 on the batch's known-motion pair (and needs one)."""
    from usflow.losses.registration import sequence_flow_error

    torch.manual_seed(0)
    batch = {k: torch.rand(2, 1, 64, 64) for k in ("deformed", "reference", "known_deformed", "known_reference")}
    batch["known_flow"] = torch.full((2, 2, 64, 64), 1.0)
    batch["known_valid"] = torch.ones(2, 64, 64, dtype=torch.bool)
    plain = UnsupervisedRegistrationLoss()(net=Fixed(), batch=batch)
    with_term = UnsupervisedRegistrationLoss(known_motion_weight=0.5)(net=Fixed(), batch=batch)
    # iteration 0 misses by 1 px per component (L1 2), the last one is exact: weights 0.8/1.8 and 1/1.8
    assert abs(float(with_term["known_motion"]) - 2 * 0.8 / 1.8) < 1e-5
    torch.testing.assert_close(with_term["loss"], plain["loss"] + 0.5 * with_term["known_motion"])
    batch["known_valid"][:, :, :32] = False
    flows = Fixed().iterations(batch["known_deformed"], batch["known_reference"])
    torch.testing.assert_close(sequence_flow_error(flows, batch["known_flow"], batch["known_valid"], 0.8), with_term["known_motion"])
    with pytest.raises(KeyError, match="data.known_motion"):
        UnsupervisedRegistrationLoss(known_motion_weight=0.5)(net=Fixed(), batch={k: batch[k] for k in ("deformed", "reference")})
    with pytest.raises(ValueError, match="known_motion_weight"):
        UnsupervisedRegistrationLoss(known_motion_weight=-1.0)


class StartRecorder(torch.nn.Module):
    """One iteration returning its start (zero without one), recording every ``flow_init`` it was given."""

    def __init__(self):
        super().__init__()
        self.starts = []

    def iterations(self, deformed, reference, flow_init=None):
        self.starts.append(flow_init)
        return [torch.zeros(deformed.shape[0], 2, *deformed.shape[-2:]) if flow_init is None else flow_init]


def test_warm_start_term_starts_the_known_pair_from_its_flow_plus_a_smooth_bounded_error():
    torch.manual_seed(0)
    batch = {k: torch.rand(3, 1, 64, 64) for k in ("deformed", "reference", "known_deformed", "known_reference")}
    batch["known_flow"] = torch.full((3, 2, 64, 64), 2.0)
    batch["known_valid"] = torch.ones(3, 64, 64, dtype=torch.bool)
    net = StartRecorder()
    terms = UnsupervisedRegistrationLoss(known_motion_weight=1.0, warm_start_probability=1.0, warm_start_px=3.0)(net=net, batch=batch)
    photometric, known = net.starts  # the dataset's pair from zero, the known pair from its flow + an error
    assert photometric is None and known is not None
    error = known - batch["known_flow"]
    peaks = error.abs().amax(dim=(1, 2, 3))
    assert (peaks <= 3.0 + 1e-5).all() and (peaks > 0).all() and len(set(peaks.tolist())) == 3  # each pair its own size
    assert float(error.diff(dim=-1).abs().max()) < 0.1 * float(peaks.max())  # smooth: small steps between neighbours
    assert float(terms["known_motion"]) == pytest.approx(float(error.abs().sum(dim=1).mean()), rel=1e-5)
    net = StartRecorder()
    UnsupervisedRegistrationLoss(known_motion_weight=1.0)(net=net, batch=batch)
    assert net.starts == [None, None]  # the default: every pair from zero flow
    with pytest.raises(ValueError, match="known_motion_weight > 0"):
        UnsupervisedRegistrationLoss(warm_start_probability=0.5)
    with pytest.raises(ValueError, match="warm_start_probability"):
        UnsupervisedRegistrationLoss(known_motion_weight=1.0, warm_start_probability=1.5)


class OffByOne(StartRecorder):
    """Returns its start plus 1 px, recording every start and whether gradients were on."""

    def __init__(self):
        super().__init__()
        self.grad = []

    def iterations(self, deformed, reference, flow_init=None):
        self.grad.append(torch.is_grad_enabled())
        return [super().iterations(deformed, reference, flow_init)[0] + 1.0]


def test_a_warm_start_chain_starts_the_known_pair_from_the_networks_own_answers_without_gradient():
    torch.manual_seed(0)
    batch = {k: torch.rand(2, 1, 32, 32) for k in ("deformed", "reference", "known_deformed", "known_reference")}
    batch["known_flow"] = torch.zeros(2, 2, 32, 32)
    batch["known_valid"] = torch.ones(2, 32, 32, dtype=torch.bool)
    net = OffByOne()
    terms = UnsupervisedRegistrationLoss(known_motion_weight=1.0, warm_start_probability=1.0, warm_start_px=0.0,
                                         warm_start_chain=3)(net=net, batch=batch)
    assert net.starts[0] is None and net.grad == [True, False, False, False, True]  # the pair, 3 own passes, the graded one
    assert [float(s.mean()) for s in net.starts[1:]] == [0.0, 1.0, 2.0, 3.0]  # each pass starts from the last one's answer
    assert float(terms["known_motion"]) == pytest.approx(2 * 4.0)  # L1 of both components, 4 px off after 4 passes
    with pytest.raises(ValueError, match="warm_start_chain: expected a whole number"):
        UnsupervisedRegistrationLoss(known_motion_weight=1.0, warm_start_probability=1.0, warm_start_chain=1.5)


def test_teacher_term_distils_the_teachers_flow_where_it_is_valid():
    """teacher_weight adds RAFT's sequence L1 of the pair's own flows against the teacher's, on valid pixels."""
    from usflow.losses.registration import sequence_flow_error

    torch.manual_seed(0)
    batch = {k: torch.rand(2, 1, 64, 64) for k in ("deformed", "reference")}
    batch["teacher_flow"] = torch.full((2, 2, 64, 64), 1.0)
    batch["teacher_valid"] = torch.ones(2, 64, 64, dtype=torch.bool)
    plain = UnsupervisedRegistrationLoss()(net=Fixed(), batch=batch)
    with_term = UnsupervisedRegistrationLoss(teacher_weight=0.5)(net=Fixed(), batch=batch)
    assert abs(float(with_term["teacher"]) - 2 * 0.8 / 1.8) < 1e-5  # as the known-motion term, on the pair itself
    torch.testing.assert_close(with_term["loss"], plain["loss"] + 0.5 * with_term["teacher"])
    batch["teacher_flow"][..., :32] += 7.0  # wrong labels where the teacher is masked change nothing
    batch["teacher_valid"][..., :32] = False
    torch.testing.assert_close(UnsupervisedRegistrationLoss(teacher_weight=0.5)(net=Fixed(), batch=batch)["teacher"], with_term["teacher"])
    flows = Fixed().iterations(batch["deformed"], batch["reference"])
    torch.testing.assert_close(sequence_flow_error(flows, batch["teacher_flow"], batch["teacher_valid"], 0.8), with_term["teacher"])
    with pytest.raises(KeyError, match="data.teacher"):
        UnsupervisedRegistrationLoss(teacher_weight=0.5)(net=Fixed(), batch={k: batch[k] for k in ("deformed", "reference")})
    with pytest.raises(ValueError, match="teacher_weight"):
        UnsupervisedRegistrationLoss(teacher_weight=-1.0)


def test_out_of_view_mask_ignores_pixels_whose_source_left_the_image():
    """With mask_out_of_view, what the deformed image shows where the flow points outside the reference (tissue
    that entered the view) does not change the similarity term; without it, it does."""

    class FromBelow(torch.nn.Module):
        def iterations(self, deformed, reference):
            flow = deformed.new_zeros(deformed.shape[0], 2, *deformed.shape[-2:])
            flow[:, 1, 48:] = 30.0  # the bottom rows come from below the image
            return [flow]

    torch.manual_seed(0)
    image = torch.nn.functional.avg_pool2d(torch.rand(2, 1, 68, 68), 5, stride=1)
    batch = {"deformed": image, "reference": image}
    changed = {**batch, "deformed": image.clone()}
    changed["deformed"][..., 48:, :] = 1.0 - image[..., 48:, :]
    masked, plain = UnsupervisedRegistrationLoss(mask_out_of_view=True), UnsupervisedRegistrationLoss()
    torch.testing.assert_close(masked(net=FromBelow(), batch=batch)["similarity"], masked(net=FromBelow(), batch=changed)["similarity"])
    assert abs(float(plain(net=FromBelow(), batch=batch)["similarity"] - plain(net=FromBelow(), batch=changed)["similarity"])) > 5e-4
