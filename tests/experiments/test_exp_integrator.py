"""The paper's integrator result on the double integrator (small budget, one shared run)."""

from __future__ import annotations

import pytest

from training.experiments.integrator import settling_time

pytestmark = pytest.mark.slow  # the shared run trains and simulates three controllers (~1 min)


def test_pd_only_keeps_the_offset_of_minus_g_over_kp(integrator_run):
    config, summary, _ = integrator_run
    expected = -config.disturbance / config.gains.kp  # −0.1
    assert abs(summary["pd"]["e_ss"] - expected) < 0.03


def test_iwta_removes_the_offset(integrator_run):
    _, summary, _ = integrator_run
    assert abs(summary["iwta"]["e_ss"]) <= 0.0015  # the bar: the paper's IWTA reaches zero
    assert abs(summary["iwta"]["e_ss"]) < 0.05 * abs(summary["pd"]["e_ss"])


def test_recurrent_integrator_reduces_but_does_not_remove_the_offset(integrator_run):
    _, summary, _ = integrator_run
    recurrent = summary["recurrent"]
    assert abs(summary["iwta"]["e_ss"]) < abs(recurrent["e_ss"]) < 0.5 * abs(summary["pd"]["e_ss"])
    assert all(v < 0 for v in recurrent["e_ss_runs"])  # a systematic offset, not noise


def test_controllers_settle_and_training_lowered_the_loss(integrator_run):
    _, summary, traces = integrator_run
    for kind in ("pd", "iwta"):
        assert summary[kind]["settling_s"] is not None and summary[kind]["settling_s"] < 9.0
        assert summary[kind]["train_loss_last"] < summary[kind]["train_loss_first"]
    assert traces["iwta"]["position"].shape[1] == 4


def test_settling_time_finds_the_last_exit_from_the_band():
    import numpy as np

    t = np.arange(6) * 1.0
    assert settling_time(t, np.array([1.0, 0.5, 0.2, 0.0, 0.0, 0.0]), 0.0) == 3.0
    assert settling_time(t, np.array([1.0, 0.5, 0.2, 0.0, 0.0, 0.3]), 0.0) is None
