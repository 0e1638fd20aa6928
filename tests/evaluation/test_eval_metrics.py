"""The imitation metrics on signals whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from training.metrics import band_limit, best_lag, pearson, score_term

RATE = 500.0


def _noise(seed: int, n: int = 5000) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def test_perfect_prediction_scores_one_and_zero():
    x = _noise(0)
    s = score_term([(x, x)])
    assert s.r == pytest.approx(1.0)
    assert s.nmse == pytest.approx(0.0)
    assert s.lag == 0
    assert s.gain == pytest.approx(1.0)


def test_mean_prediction_has_nmse_one_and_scaled_prediction_has_its_gain():
    x = _noise(1)
    s_mean = score_term([(np.full_like(x, x.mean()) + 1e-12 * _noise(2), x)])
    assert s_mean.nmse == pytest.approx(1.0, abs=1e-6)
    x = x - x.mean()
    s_half = score_term([(0.5 * x, x)])
    assert s_half.gain == pytest.approx(0.5)
    assert s_half.r == pytest.approx(1.0)
    assert s_half.nmse == pytest.approx(0.25)


def test_lag_of_a_delayed_prediction_is_found():
    x = band_limit(_noise(3, 6000), RATE, 30.0)
    delay = 23
    pred = np.concatenate([np.zeros(delay), x[:-delay]])  # pred[t + 23] = x[t]
    assert best_lag([(pred, x)], max_lag=50) == delay
    assert score_term([(pred, x)]).r < 0.9  # at zero lag the delay costs correlation


def test_lag_never_pairs_samples_across_flights():
    a, b = _noise(4, 3000), _noise(5, 3000)
    # Each flight predicted exactly at lag 0: pooling must keep that, whatever the other flight holds.
    assert best_lag([(a, a), (b, b)]) == 0


def test_anticorrelated_prediction():
    x = _noise(6)
    assert pearson(-x, x) == pytest.approx(-1.0)


def test_band_limit_keeps_the_control_band_and_removes_vibration():
    t = np.arange(5000) / RATE
    slow = np.sin(2 * np.pi * 2.0 * t)
    fast = np.sin(2 * np.pi * 120.0 * t)
    out = band_limit(slow + fast, RATE)
    core = slice(500, -500)
    assert np.max(np.abs(out[core] - slow[core])) < 0.02  # zero phase: no lag on the 2 Hz part
    assert np.std(band_limit(fast, RATE)[core]) < 0.01
