"""Windup: the IWTA integral saturates and recovers; the saturation tie and the authors' 5x."""

from __future__ import annotations

import pytest

from training.experiments.windup import run_windup_experiment


@pytest.fixture(scope="module")
def windup():
    return run_windup_experiment(magnitude=100.0, positive_s=2.0, negative_s=1.5)


def test_pid_reference_saturates_at_ki_ilimit_and_recovers_in_ilimit_over_e(windup):
    metrics, _ = windup
    assert metrics["pid"]["plateau_ratio"] == pytest.approx(1.0)
    assert metrics["pid"]["recovery_s"] == pytest.approx(33.3 / 100.0, abs=0.004)


def test_iwta_integral_saturates_flat(windup):
    _, traces = windup
    i_term = traces["snn_corrected"]
    late, later = sum(i_term[600:800]) / 200, sum(i_term[800:1000]) / 200  # 1.2-1.6 s and 1.6-2 s
    assert abs(later - late) < 0.03 * abs(later)  # no further growth: saturated


def test_corrected_tie_saturates_where_the_pid_does_and_recovers_about_as_fast(windup):
    metrics, _ = windup
    assert metrics["snn_corrected"]["plateau_ratio"] == pytest.approx(1.0, abs=0.05)
    assert 1.0 <= metrics["snn_corrected"]["recovery_ratio"] < 1.6


def test_formula_tie_saturates_at_three_quarters(windup):
    """``param_table``'s I_sat assumes the losing neuron silent at the bound; it fires at 1/4 rate."""
    metrics, _ = windup
    assert metrics["snn_tied"]["plateau_ratio"] == pytest.approx(0.75, abs=0.04)


def test_authors_network_saturates_at_about_five_times_the_pid(shared_data):
    metrics, _ = run_windup_experiment(
        magnitude=100.0, positive_s=3.0, negative_s=3.0, tinysnn=shared_data / "tinysnn" / "model_v2.pt"
    )
    assert 4.5 < metrics["tinysnn"]["plateau_ratio"] < 6.0
    assert metrics["tinysnn"]["recovery_ratio"] > 3.0
