"""The discrete ↔ continuous mapping restores every f32 decay and gives a unit Euler input gain."""

from __future__ import annotations

import numpy as np
import pytest

from training.nir import mapping

F32 = np.float32


@pytest.mark.parametrize("dt", [0.002, 1e-4, 0.0123])
def test_decays_round_trip_bit_exact_in_the_range_tau_can_hold(dt):
    rng = np.random.default_rng(1)
    decays = np.concatenate(
        [
            rng.uniform(0, 1, 200_000).astype(F32),
            np.exp(rng.uniform(np.log(1e-6), 0, 50_000)).astype(F32),
            np.array([0.0, 1.0, np.nextafter(F32(1), F32(0)), 0.5, 0.9], F32),
        ]
    )
    tau = mapping.tau_from_decay(decays, dt)
    assert np.all(np.isfinite(tau)) and np.all(tau >= dt)
    assert mapping.decay_from_tau(tau, dt).tobytes() == decays.tobytes()


def test_euler_input_gain_is_one_and_no_leak_is_finite():
    decays = np.array([0.0, 0.3, 0.97, 1.0], F32)
    tau = mapping.tau_from_decay(decays)
    np.testing.assert_allclose(mapping.euler_gain(tau, mapping.unit_gain(tau)), 1.0, rtol=1e-15)
    assert tau[-1] == mapping.NO_LEAK_TAU_STEPS * mapping.DT_S
    # an exact-exponential consumer also sees no leak for the no-leak τ
    assert F32(np.exp(-mapping.DT_S / tau[-1])) == F32(1.0)


def test_zoh_equivalent_of_the_euler_mapping():
    zoh, gain = mapping.zoh_equivalent(np.array([0.0, 0.5, 1.0], F32))
    np.testing.assert_allclose(zoh, [np.exp(-1), np.exp(-0.5), 1.0], rtol=1e-6)
    np.testing.assert_allclose(gain, [1 - np.exp(-1), (1 - np.exp(-0.5)) / 0.5, 1.0], rtol=1e-6)
