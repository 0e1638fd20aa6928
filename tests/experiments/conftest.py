"""One small integrator run shared by the experiment tests (each controller trained once)."""

from __future__ import annotations

import pytest

from training.experiments.integrator import IntegratorConfig, run_integrator_experiment


@pytest.fixture(scope="session")
def integrator_run():
    config = IntegratorConfig(train_steps=12, runs=4, duration_s=10.0, tail_s=4.0)
    summary, traces = run_integrator_experiment(config)
    return config, summary, traces
