"""The D pathway, as initialised from the PID, on a ramp and on a sine (averaged over a batch)."""

import math

import numpy as np
import pytest
import torch

from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import SpikingRateController, init_from_pid

QUIET = pytest.mark.parametrize("quiet", [(), ("d",)], ids=["authors-encoder", "quiet-encoder"])


def _d_term(error: np.ndarray, quiet: tuple[str, ...], batch: int = 96) -> np.ndarray:
    model = SpikingRateController(axes=(0,))
    init_from_pid(model, DEFAULT_RATE_GAINS, quiet_encoders=quiet)
    setpoint = torch.from_numpy(error.astype(np.float32))[:, None, None].expand(-1, batch, 1).contiguous()
    with torch.no_grad():
        terms, _ = model(setpoint, torch.zeros_like(setpoint), generator=torch.Generator().manual_seed(3))
    return terms[:, :, 0, 2].mean(dim=1).numpy()


@QUIET
def test_ramp_gives_a_constant_proportional_to_the_slope(quiet):
    slope = 0.5  # deg/s per step
    error = -100.0 + slope * np.arange(400)
    d = _d_term(error, quiet)
    expected = 2.5 * 500 * slope  # the PID's kd·de/dt: 625 command units
    plateau = d[100:350].mean()
    assert abs(plateau - expected) < 0.3 * expected
    flat = _d_term(np.full(400, 40.0), quiet)[100:350].mean()
    assert abs(flat) < 0.15 * expected  # a constant input has no derivative


@QUIET
def test_sine_output_follows_the_derivative(quiet):
    steps = np.arange(1000)
    omega = 2 * math.pi * 2.0 / 500  # 2 Hz at 500 Hz
    error = 80.0 * np.sin(omega * steps)
    d = _d_term(error, quiet)[200:]
    derivative = np.cos(omega * steps)[200:]
    signal = np.sin(omega * steps)[200:]
    assert np.corrcoef(d, derivative)[0, 1] > 0.8
    assert abs(np.corrcoef(d, signal)[0, 1]) < 0.6


def test_quiet_encoders_are_silent_at_zero_error():
    model = SpikingRateController(axes=(0,))
    init_from_pid(model, DEFAULT_RATE_GAINS, quiet_encoders=("p", "d"))
    zeros = torch.zeros(50, 4, 1)
    with torch.no_grad():
        terms, _ = model(zeros, zeros, generator=torch.Generator().manual_seed(0))
    assert torch.all(terms[..., 0] == 0) and torch.all(terms[..., 2] == 0)  # P and D: no spikes at all
    assert torch.any(terms[..., 1] != 0)  # I keeps the constant drive of α = 0.5 (and its noise)
    with pytest.raises(ValueError, match="p and d only"):
        init_from_pid(model, DEFAULT_RATE_GAINS, quiet_encoders=("i",))
