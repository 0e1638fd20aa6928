"""Windup: the IWTA integral saturates at the PID's limit and recovers about as fast; the authors' 5x."""

from __future__ import annotations

import numpy as np
import pytest

from training.experiments.windup import integral_term, run_windup_experiment, tied_network
from training.models import ResolvedModel
from training.pid import DEFAULT_RATE_GAINS
from training.snn.params import RngKind


@pytest.fixture(scope="module")
def windup():
    return run_windup_experiment(magnitude=100.0, positive_s=2.0, negative_s=1.5)


def test_pid_reference_saturates_at_ki_ilimit_and_recovers_in_ilimit_over_e(windup):
    metrics, _ = windup
    assert metrics["pid"]["plateau_ratio"] == pytest.approx(1.0)
    assert metrics["pid"]["recovery_s"] == pytest.approx(33.3 / 100.0, abs=0.004)


def test_iwta_integral_saturates_flat(windup):
    _, traces = windup
    i_term = traces["snn_tied"]
    late, later = sum(i_term[600:800]) / 200, sum(i_term[800:1000]) / 200  # 1.2-1.6 s and 1.6-2 s
    assert abs(later - late) < 0.03 * abs(later)  # no further growth: saturated


def test_init_from_pid_alone_saturates_where_the_pid_does_and_recovers_about_as_fast(windup):
    metrics, _ = windup
    assert 0.95 <= metrics["snn_tied"]["plateau_ratio"] <= 1.05
    assert 1.0 <= metrics["snn_tied"]["recovery_ratio"] < 1.15
    assert metrics["snn_tied"]["plateau_over_predicted"] == pytest.approx(1.0, abs=0.02)


def test_tied_integral_keeps_the_pids_small_signal_gain():
    """Below the limit the I term grows at ki·e, as the PID's (w = 0.4 makes slope and limit agree)."""
    error = np.full(300, 20.0, dtype=np.float32)
    ki = DEFAULT_RATE_GAINS["roll"].ki
    slopes = []
    for seed in (1, 2, 3, 4):
        params = tied_network(seed).to_params(rng_kind=RngKind.CTRHASH32S, rng_seed=seed)
        i_term = integral_term(ResolvedModel("snn", "tied", "init_from_pid", params=params), error)
        slopes.append((i_term[250] - i_term[100]) / 0.3 / (ki * 20.0))
    assert float(np.mean(slopes)) == pytest.approx(1.0, abs=0.1)


def test_authors_network_saturates_at_about_five_times_the_pid(shared_data):
    metrics, _ = run_windup_experiment(
        magnitude=100.0, positive_s=3.0, negative_s=3.0, tinysnn=shared_data / "tinysnn" / "model_v2.pt"
    )
    assert 4.5 < metrics["tinysnn"]["plateau_ratio"] < 6.0
    assert metrics["tinysnn"]["recovery_ratio"] > 3.0
    # The formula, derived for integrating neurons, still predicts the authors' leaky ones within 5 %.
    assert metrics["tinysnn"]["plateau_over_predicted"] == pytest.approx(1.0, abs=0.05)
