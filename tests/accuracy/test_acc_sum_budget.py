"""The sum diagnosis (training.evaluation.sum_budget): replacing a term by its target removes exactly that
term's error from the sum."""

from __future__ import annotations

import numpy as np
import pytest

from training.evaluation import FlightRun, sum_budget


def _run(seed: int, steps: int = 4000) -> FlightRun:
    rng = np.random.default_rng(seed)
    t = np.arange(steps) / 500.0
    targets = np.zeros((steps, 3, 3))
    targets[:, 0, 0] = 2000 * np.sin(2 * np.pi * 1.5 * t)
    targets[:, 0, 1] = 800 * np.sin(2 * np.pi * 0.2 * t)
    targets[:, 0, 2] = 300 * np.cos(2 * np.pi * 3.0 * t) + 200 * rng.standard_normal(steps)  # vibration
    targets[:, 1:] = np.nan  # pitch and yaw not logged: no entry
    terms = targets.copy()
    terms[:, 0, 2] = 300 * np.cos(2 * np.pi * 3.0 * t) + 600 * rng.standard_normal(steps)  # a noisy D
    return FlightRun(f"f{seed}", 500.0, terms, targets, 1000, steps - 100)


def test_replacing_the_noisy_term_recovers_the_sum_and_the_exact_terms_change_nothing():
    budget = sum_budget([_run(0), _run(1)])
    assert set(budget) == {"roll"}
    roll = budget["roll"]
    assert roll["model"] < 0.97
    assert roll["p_exact"] == pytest.approx(roll["model"])  # P and I were exact already
    assert roll["i_exact"] == pytest.approx(roll["model"])
    assert roll["d_band_exact"] > roll["model"] + 0.01
    assert roll["no_d"] > roll["model"]  # a D noisier than it is informative costs the sum
    assert roll["ceiling"] == pytest.approx(roll["d_band_exact"])
    assert roll["ceiling"] < 1.0  # the raw target's vibration is outside the band
