"""The derivative sweep: a D pathway trained on 5-7 Hz is best inside its band."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from training.experiments.derivative import (
    BANDS,
    DerivativeConfig,
    build_derivative_net,
    evaluate_d,
    init_spread_derivative,
    sines,
    tie_derivative_dc,
    train_derivative,
)
from training.snn.derivative import lag_steps


@pytest.fixture(scope="module")
def band_sweeps():
    """The paper's D pathway trained on 5-7 and on 2-10 Hz at the experiment's default budget."""
    config = DerivativeConfig()
    sweeps = {}
    for name, band in BANDS.items():
        net = build_derivative_net("paper", config)
        losses = train_derivative(net, band, config, None, name)
        sweeps[name] = (evaluate_d(net, config), losses)
    return sweeps


@pytest.mark.slow
def test_in_band_derivative_beats_out_of_band(band_sweeps):
    sweep, losses = band_sweeps["5-7"]
    mse, freqs = np.array(sweep["mse"]), np.array(sweep["freq_hz"])
    inside = (freqs >= 5.0) & (freqs <= 7.0)
    assert mse[inside].max() < 0.3
    assert mse[inside].mean() < 0.2 * mse[~inside].mean()
    assert mse[freqs == 6.0][0] < min(mse[freqs == 2.0][0], mse[freqs == 12.0][0])
    assert sweep["pearson_loss"][5] < sweep["pearson_loss"][11]  # 6 Hz against 12 Hz
    assert losses[-1] < losses[0]


@pytest.mark.slow
def test_wider_band_lowers_the_overall_error_without_fixing_the_extremes(band_sweeps):
    narrow, wide = np.array(band_sweeps["5-7"][0]["mse"]), np.array(band_sweeps["2-10"][0]["mse"])
    # Mean normalised MSE over 1-15 Hz; seeds 1-4 give ratios 0.26-0.70 (docs/experiments.md).
    assert wide.mean() < 0.9 * narrow.mean()
    assert wide[0] > 1.0 and wide[-1] > 0.5  # 1 Hz and 15 Hz: still no better than (or near) zero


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
