"""The known-answer checks of usflow.eval.known_motion: they pass for a correct registrar and catch a template."""

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from usflow.baselines import FarnebackRegistrar, IdentityRegistrar
from usflow.eval.known_motion import (CHECKS, identical_motion_by_echo, known_motion_checks, own_start_errors, shift_error_parts,
                                      shift_gain, smooth_warp, translation_error)
from usflow.flow import flow_to_torch


def _frame(seed=0, shape=(96, 112)):
    rng = np.random.default_rng(seed)
    img = gaussian_filter(rng.random(shape), 1.5)
    return np.rint((img - img.min()) / np.ptp(img) * 255).astype(np.uint8)


class Template(torch.nn.Module):
    """Always the same flow, whatever the images: what a network that learnt a template does."""

    def forward(self, deformed, reference):
        flow = torch.zeros(deformed.shape[0], 2, *deformed.shape[-2:])
        flow[:, 1] = 3.0
        return flow


def test_identity_passes_the_zero_checks_and_fails_the_moving_ones():
    result = known_motion_checks(IdentityRegistrar(), _frame())
    assert set(result) == set(CHECKS)
    assert result["identical_px"] == 0 and result["noisy_copies_px"] == 0
    assert abs(result["shift_error_px"] - np.hypot(2.0, 1.0)) < 1e-5 and result["warp_error_px"] > 0.5


def test_a_classical_method_recovers_the_known_motions():
    result = known_motion_checks(FarnebackRegistrar(), _frame(1))
    assert result["identical_px"] < 0.01 and result["noisy_copies_px"] < 0.2
    assert result["shift_error_px"] < 0.3 and result["warp_error_px"] < 0.6


def test_a_template_is_caught():
    result = known_motion_checks(Template(), _frame(2))
    assert abs(result["identical_px"] - 3.0) < 1e-5 and abs(result["noisy_copies_px"] - 3.0) < 1e-5


def test_smooth_warp_reaches_its_amplitude():
    field = smooth_warp((64, 80), np.random.default_rng(0), 4.0)
    assert field.shape == (64, 80, 2) and abs(np.abs(field).max() - 4.0) < 1e-5


def test_shift_gain_is_one_for_a_registrar_that_reads_the_shift_and_shows_a_shrinking_one():
    frame = _frame(3)
    for axis in ("lateral", "axial"):
        assert abs(shift_gain(FarnebackRegistrar(), frame, 2.0, axis) - 1.0) < 0.1
        assert shift_gain(IdentityRegistrar(), frame, 2.0, axis) == 0.0

    class Halves(torch.nn.Module):  # reads the motion, reports half of it
        def forward(self, deformed, reference):
            return 0.5 * FarnebackRegistrar()(deformed, reference)

    assert abs(shift_gain(Halves(), frame, 2.0, "lateral") - 0.5) < 0.05
    with pytest.raises(ValueError, match="axis"):
        shift_gain(IdentityRegistrar(), frame, 2.0, "depth")


def test_translation_error_stays_flat_for_a_registrar_that_matches_and_grows_for_one_with_a_varying_gain():
    frame = _frame(5)

    class PatchyGain(torch.nn.Module):  # reads the motion at a gain of 0.8 on the left half and 1.2 on the right
        def forward(self, deformed, reference):
            flow = FarnebackRegistrar()(deformed, reference)
            gain = torch.ones_like(flow)
            gain[..., : flow.shape[-1] // 2], gain[..., flow.shape[-1] // 2:] = 0.8, 1.2
            return flow * gain

    for axis in ("lateral", "axial"):
        exact = [translation_error(FarnebackRegistrar(), frame, px, axis) for px in (1.0, 4.0)]
        assert max(exact) < 0.2
        patchy = [translation_error(PatchyGain(), frame, px, axis) for px in (1.0, 4.0)]
        assert abs(patchy[0] - 0.2) < 0.1 and abs(patchy[1] - 0.8) < 0.15  # a fifth of the shift, whatever its size
        assert abs(translation_error(IdentityRegistrar(), frame, -3.0, axis) - 3.0) < 1e-5
    with pytest.raises(ValueError, match="axis"):
        translation_error(IdentityRegistrar(), frame, 0.0, "lateral")


def test_shift_error_parts_tell_a_misread_shift_from_a_flow_that_strays():
    frame = _frame(4)

    class Offset(torch.nn.Module):  # reads the shift, then adds a constant (0.3, 0.4) px: bias 0.5, no spread
        def forward(self, deformed, reference):
            flow = FarnebackRegistrar()(deformed, reference)
            return flow + torch.tensor([0.3, 0.4]).view(1, 2, 1, 1)

    class Ripple(torch.nn.Module):  # a stripe pattern of ±1 px around zero: median zero, spread 1
        def forward(self, deformed, reference):
            flow = torch.zeros(deformed.shape[0], 2, *deformed.shape[-2:])
            flow[:, 0, :, 0::2], flow[:, 0, :, 1::2] = 1.0, -1.0
            return flow

    exact = shift_error_parts(FarnebackRegistrar(), frame)
    assert exact["bias_px"] < 0.1 and exact["spread_px"] < 0.3
    offset = shift_error_parts(Offset(), frame)
    assert abs(offset["bias_px"] - 0.5) < 0.1 and abs(offset["spread_px"] - exact["spread_px"]) < 1e-4
    ripple = shift_error_parts(Ripple(), frame)
    assert abs(ripple["spread_px"] - 1.0) < 1e-5 and abs(ripple["bias_px"] - np.hypot(2.0, 1.0)) < 1e-5
    identity = shift_error_parts(IdentityRegistrar(), frame)
    assert abs(identity["bias_px"] - np.hypot(2.0, 1.0)) < 1e-5 and identity["spread_px"] == 0
    assert np.isnan(identity["spread_follows_identical"])  # no flow to correlate
    assert abs(ripple["spread_follows_identical"] - 1.0) < 1e-5  # the ripple is there between identical frames too


def test_a_spread_that_repeats_the_identical_frame_flow_is_told_from_noise():
    frame = _frame(5)
    pattern = torch.from_numpy(smooth_warp(frame.shape, np.random.default_rng(1), 1.0)).permute(2, 0, 1)[None]

    class TemplatePlusMotion(torch.nn.Module):  # reads the motion, and adds the same pattern whatever the images
        def forward(self, deformed, reference):
            return FarnebackRegistrar()(deformed, reference) + pattern

    class NoisyMotion(torch.nn.Module):  # reads the motion, plus fresh smooth noise on every call
        def __init__(self):
            super().__init__()
            self.rng = np.random.default_rng(2)

        def forward(self, deformed, reference):
            noise = smooth_warp(frame.shape, self.rng, 1.0)
            return FarnebackRegistrar()(deformed, reference) + torch.from_numpy(noise).permute(2, 0, 1)[None]

    assert shift_error_parts(TemplatePlusMotion(), frame)["spread_follows_identical"] > 0.9
    assert abs(shift_error_parts(NoisyMotion(), frame)["spread_follows_identical"]) < 0.5


class DarkRegionsMove(torch.nn.Module):
    """2 px of axial motion wherever the reference is darker than 0.02, none elsewhere: a prior that fluid moves."""

    def forward(self, deformed, reference):
        flow = torch.zeros(reference.shape[0], 2, *reference.shape[-2:])
        flow[:, 1] = 2.0 * (reference[:, 0] < 0.02)
        return flow


def test_identical_frame_motion_is_placed_on_the_anechoic_pixels_or_the_rest():
    frame = _frame(3, shape=(96, 96)).astype(np.float32) / 255 * 0.8 + 0.2  # tissue only, no pixel below 0.2
    fluid = frame.copy()
    fluid[20:60, 30:80] = 0.0  # a black region, 40 × 50 px
    parts = identical_motion_by_echo(DarkRegionsMove(), fluid)
    inner = 80 * 80
    assert abs(parts["anechoic_share"] - 34 * 44 / inner) < 0.03  # the region less its blurred rim, inside the margin
    anechoic = parts["anechoic_share"] * inner
    rim = (40 * 50 - anechoic) / (inner - anechoic)  # black pixels the blur leaves echoic: they move too
    assert abs(parts["anechoic_px"] - 2.0) < 1e-5 and abs(parts["echoic_px"] - 2.0 * rim) < 1e-4
    none = identical_motion_by_echo(DarkRegionsMove(), frame)
    assert none["anechoic_share"] == 0 and np.isnan(none["anechoic_px"]) and none["echoic_px"] == 0
    flat = identical_motion_by_echo(Template(), fluid)  # a template moves both parts alike
    assert abs(flat["anechoic_px"] - 3.0) < 1e-5 and abs(flat["echoic_px"] - 3.0) < 1e-5


class Drifter(torch.nn.Module):
    """Answers ``truth`` from zero and, from a start, the start moved by ``step`` px along x: a registrar whose
    answer, given back as its start, moves each time."""

    def __init__(self, truth, step):
        super().__init__()
        self.truth, self.step, self.starts = flow_to_torch(truth)[None], step, []

    def forward(self, deformed, reference, flow_init=None):
        self.starts.append(flow_init)
        if flow_init is None:
            return self.truth.clone()
        return flow_init + torch.tensor([self.step, 0.0]).view(1, 2, 1, 1)


def test_own_start_errors_stay_flat_for_a_stable_answer_and_grow_by_each_passs_drift():
    frame = _frame(5, (64, 64))
    truth = smooth_warp(frame.shape, np.random.default_rng(3), 4.0)
    steady, drifting = Drifter(truth, 0.0), Drifter(truth, 0.25)
    assert own_start_errors(steady, frame, passes=4, seed=3) == pytest.approx([0.0] * 4, abs=1e-5)
    assert own_start_errors(drifting, frame, passes=4, seed=3) == pytest.approx([0.0, 0.25, 0.5, 0.75], abs=1e-5)
    assert drifting.starts[0] is None and len(drifting.starts) == 4  # from zero, then 3 passes from its own answers
    with pytest.raises(ValueError, match="passes: expected at least 1"):
        own_start_errors(steady, frame, passes=0)
