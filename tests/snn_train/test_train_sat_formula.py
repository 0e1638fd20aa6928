"""The integral saturation formula (``param_table.integral_saturation``) against the deployed network."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from training.models import ResolvedModel
from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import (
    integral_saturation,
    integral_saturation_levels,
    pid_integral_limits,
    saturation_penalty,
)


def _roll_network(**i_values) -> SpikingRateController:
    net = SpikingRateController(axes=(0,))
    init_from_pid(net, DEFAULT_RATE_GAINS, seed=3, quiet_encoders=("p", "d"))
    with torch.no_grad():
        for name, value in i_values.items():
            getattr(net.pathways["i"], name).fill_(value)
    return net


def _saturated_i_term(net: SpikingRateController, error_deg_s: float) -> float:
    """Mean roll I term over the last second of 3 s of a held error (reference inference)."""
    setpoint = np.zeros((1500, 3), dtype=np.float32)
    setpoint[:, 0] = error_deg_s
    model = ResolvedModel("snn", "probe", "test", params=net.to_params(rng_seed=5))
    return float(np.mean(model.run_open_loop(setpoint, np.zeros_like(setpoint))[1000:, 0, 1]))


@pytest.mark.parametrize(
    "i_values",
    [
        {},  # the initialisation: w = 0.4, δv ≈ 0.96, the loser at ~0.18 of the steps
        {"w_in": 0.6, "decay_v": 0.95},  # a stronger current and a leak: the loser at ~0.28
        {"enc_offset": 0.4, "w_in": 0.7},  # offset off 0.5: the pair's rates sum to 2α = 0.8
    ],
)
def test_formula_predicts_the_saturated_i_term(i_values):
    net = _roll_network(**i_values)
    for error in (100.0, -100.0):
        measured = _saturated_i_term(net, error)
        predicted = integral_saturation_levels(net, abs(error))[0].detach()
        # S < 0: a positive error drives the odd encoder units, so the odd neurons win (column 1); O < 0
        # turns their negative readout into a positive I term.
        expected = float(predicted[1]) if error > 0 else -float(predicted[0])
        assert measured == pytest.approx(expected, rel=0.03)


def test_init_ties_the_formula_and_the_penalty_sees_the_losing_neuron():
    net = _roll_network()
    limits = pid_integral_limits(net, DEFAULT_RATE_GAINS)
    assert integral_saturation(net).tolist() == pytest.approx(limits.tolist(), rel=1e-5)
    assert saturation_penalty(net, limits).item() == 0.0
    with torch.no_grad():
        net.pathways["i"].w_in.fill_(0.6)  # same output weights; the loser fires at ~0.28, not ~0.18
    ratio = float(integral_saturation(net)[0].detach() / limits[0])
    assert ratio == pytest.approx((1.0 - 0.28) / (1.0 - 0.18), rel=0.02)
    penalty = saturation_penalty(net, limits)
    assert penalty.item() == pytest.approx(abs(ratio - 1.0) - 0.05, abs=1e-3)
    penalty.backward()
    assert net.pathways["i"].w_in.grad.abs().sum().item() > 0.0  # training can fix it through w too


def test_a_network_without_threshold_adaptation_keeps_finite_integral_weights():
    net = SpikingRateController(axes=(0,), iwta_mask=0)
    init_from_pid(net, DEFAULT_RATE_GAINS)
    assert torch.isfinite(net.pathways["i"].w_out).all()
    assert integral_saturation(net).item() == 0.0  # no counter, no saturation level
