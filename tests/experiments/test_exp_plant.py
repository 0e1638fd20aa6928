"""The benchmark plant, its conventional controllers and the recurrent integral group on their own."""

from __future__ import annotations

import numpy as np
import torch

from training.experiments.plant import PlantGains, plant_step, simulate_conventional
from training.experiments.recurrent import RecurrentIntegrator, init_recurrent_from_pid


def _benchmark(gains: PlantGains, seconds: float = 10.0):
    steps = int(seconds * 500)
    return simulate_conventional(gains, np.array([[0.3, 0.0]]), np.array([4.0]), np.zeros((steps, 1)))


def test_plant_step_is_the_discrete_double_integrator():
    state = plant_step(np.array([[1.0, 2.0]]), np.array([5.0]), np.array([4.0]), dt=0.1)
    np.testing.assert_allclose(state, [[1.0 + 0.2 + 0.005, 2.0 + 0.1]])


def test_conventional_pd_settles_at_minus_g_over_kp_and_pid_at_zero():
    gains = PlantGains()
    pd = _benchmark(gains.pd()).position[-500:, 0].mean()
    pid = _benchmark(gains).position[-500:, 0].mean()
    assert abs(pd - (-4.0 / gains.kp)) < 1e-3
    assert abs(pid) < 1e-4


def test_recurrent_group_integrates_at_unit_loop_gain_and_leaks_below():
    """A constant error: at λ = 1 the I term keeps growing, at λ = 0.9 it stops early (a leaky memory)."""
    ki, i_limit = 100.0, 100.0
    error = torch.full((600, 2), 20.0)
    finals = {}
    for gain in (1.0, 0.9):
        group = RecurrentIntegrator(n_pairs=20)
        init_recurrent_from_pid(group, ki, i_limit, 500.0, loop_gain=gain)
        with torch.no_grad():
            term, _ = group(error, generator=torch.Generator().manual_seed(3))
        finals[gain] = term.mean(dim=1)
    ramp = finals[1.0]
    assert ramp[-1] > 2.0 * ramp[300] > 0  # still integrating: it doubles from 0.6 s to 1.2 s
    assert finals[0.9][-1] < 0.3 * ramp[-1]


def test_over_represented_recurrent_group_runs_away_to_the_rail():
    """λ > 1: with no input at all, the spike noise is amplified until every pair sits at ±saturation."""
    ki, i_limit = 100.0, 100.0
    finals = {}
    for gain in (1.0, 1.1):
        group = RecurrentIntegrator(n_pairs=20)
        init_recurrent_from_pid(group, ki, i_limit, 500.0, loop_gain=gain)
        with torch.no_grad():
            term, _ = group(torch.zeros(2000, 4), generator=torch.Generator().manual_seed(3))
        finals[gain] = term[-200:].mean(dim=0).abs()
    saturation = ki * i_limit
    assert torch.all(finals[1.1] > 0.95 * saturation)
    assert torch.all(finals[1.0] < 0.1 * saturation)
