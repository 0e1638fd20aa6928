"""Fixtures of the reference-network tests: small random parameter sets and the authors' network."""

from __future__ import annotations

import numpy as np
import pytest

from training.snn.params import InputKind, NetworkParams, ParamSet, PathwayParams, RngKind

F32 = np.float32


def random_pathway(rng: np.random.Generator, n: int, iwta: bool, input_scale: float, out_scale: float):
    """A plausible pathway: paired ±slopes around 0.5, decays in (0.5, 1), unit thresholds."""
    slope = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) * rng.uniform(0.3, 0.9, n)
    thresh_add = np.full(n, 0.01) if iwta else np.zeros(n)
    return PathwayParams(
        input_scale=input_scale,
        tau=rng.uniform(0.5, 0.98),
        gain=rng.uniform(0.5, 2.0),
        out_scale=out_scale,
        enc_offset=rng.uniform(0.3, 0.7, n),
        enc_slope=slope,
        w_in=np.repeat(rng.uniform(0.2, 1.5, n // 2), 2),
        decay_i=rng.uniform(0.5, 1.0, n),
        decay_v=rng.uniform(0.5, 1.0, n),
        theta0=np.ones(n),
        thresh_add=thresh_add,
        counter_bound=np.where(thresh_add > 0, F32(1.0) / np.maximum(thresh_add, 1e-30), 0.0),
        w_out=rng.normal(0.0, 0.1, n),
    )


def random_params(
    seed: int = 0,
    n_units=(8, 8, 16),
    n_sets: int = 3,
    rng_kind: RngKind = RngKind.CTRHASH32,
    axis_mask: int = 0b111,
) -> NetworkParams:
    rng = np.random.default_rng(seed)
    sets = tuple(
        ParamSet(
            random_pathway(rng, n_units[0], False, -0.005, -12000.0),
            random_pathway(rng, n_units[1], True, -0.005, -10000.0),
            random_pathway(rng, n_units[2], False, 0.005, -10000.0),
        )
        for _ in range(n_sets)
    )
    return NetworkParams(
        param_sets=sets,
        axis_param_set=(0, 1 % n_sets, 2 % n_sets),
        axis_mask=axis_mask,
        input_kind=(InputKind.ERROR, InputKind.ERROR, InputKind.MEASUREMENT),
        rng_kind=rng_kind,
        rng_seed=1234 + seed,
    )


@pytest.fixture
def make_params():
    return random_params


@pytest.fixture(scope="session")
def tinysnn_params(shared_data):
    from training.tinysnn import import_tinysnn

    return import_tinysnn(shared_data / "tinysnn" / "model_v2.pt")


def flight_inputs(n_steps: int, seed: int = 0, amplitude: float = 60.0):
    """Smooth random setpoints and a lagging, noisy measurement [T, 3] (deg/s, f32)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) / 500.0
    setpoint = np.stack(
        [amplitude * np.sin(2 * np.pi * f * t + p) for f, p in rng.uniform(0.2, 3, (3, 2))], 1
    )
    measured = np.roll(setpoint, 10, axis=0) + rng.normal(0, 5, setpoint.shape)
    return setpoint.astype(F32), measured.astype(F32)


@pytest.fixture
def make_inputs():
    return flight_inputs
