"""The derivative sweep: a D pathway trained on 5-7 Hz is best inside its band."""

from __future__ import annotations

import math

import pytest
import torch

from training.experiments.derivative import (
    DerivativeConfig,
    build_derivative_net,
    evaluate_d,
    init_spread_derivative,
    sines,
    tie_derivative_dc,
    train_derivative,
)
from training.snn.derivative import lag_steps


@pytest.mark.slow
def test_in_band_derivative_beats_out_of_band():
    config = DerivativeConfig(train_steps=25, eval_steps=500, phases=2)
    net = build_derivative_net("paper", config)
    losses = train_derivative(net, (5.0, 7.0), config, None, "5-7")
    sweep = evaluate_d(net, config, freqs_hz=(2.0, 6.0, 12.0))
    below, inside, above = sweep["mse"]
    assert inside < below and inside < above
    assert inside < 0.3
    assert sweep["pearson_loss"][1] < sweep["pearson_loss"][2]
    assert losses[-1] < losses[0]


def test_sines_give_the_true_derivative():
    value, slope = sines(torch.tensor([2.0]), torch.tensor([0.3]), 500, amplitude=10.0)
    numeric = (value[2:, 0] - value[:-2, 0]) * 250.0  # central difference at 500 Hz
    assert torch.allclose(numeric, slope[1:-1, 0], rtol=0, atol=0.05 * 10.0 * 2 * math.pi * 2)


def test_spread_variant_keeps_the_neuron_budget_and_spreads_the_lags():
    config = DerivativeConfig()
    paper, spread = build_derivative_net("paper", config), build_derivative_net("spread", config)
    assert paper.pathways["d"].n_units == spread.pathways["d"].n_units == 160
    half = spread.pathways["d"].n_pairs // 2
    slow = spread.pathways["d"].decay_i.detach()[0, 2 * half :: 2]
    lags = [lag_steps(float(d)) for d in slow]
    assert min(lags) == pytest.approx(1.0, rel=1e-3) and max(lags) == pytest.approx(40.0, rel=1e-3)
    with pytest.raises(ValueError, match="spread lags"):
        init_spread_derivative(spread, 2.5, (5.0, 1.0))


def test_dc_tie_makes_fast_and_slow_groups_cancel_for_a_constant_input():
    """Detuned groups leak a constant input through; the projection restores the cancellation."""
    config = DerivativeConfig(eval_steps=400, phases=1)
    net = build_derivative_net("paper", config)
    path = net.pathways["d"]
    half = path.n_pairs // 2
    with torch.no_grad():
        path.enc_offset[:, :half] = 0.1  # what training does: one group gets a baseline ...
        path.w_out[:, half:] *= 1.3  # ... and the other a larger output
    leaky = evaluate_d(net, config, freqs_hz=(6.0,))["dc_leak"]
    tie_derivative_dc(net)
    tied = evaluate_d(net, config, freqs_hz=(6.0,))["dc_leak"]
    assert abs(leaky) > 1000.0
    assert abs(tied) < 0.2 * abs(leaky)
    assert torch.equal(path.enc_offset[:, :half], path.enc_offset[:, half : 2 * half])
