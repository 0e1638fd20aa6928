"""The reference rate PID against hand-computed values and against itself (scalar vs vectorised)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from training.pid import (
    DEFAULT_RATE_GAINS,
    Lpf2pCoefficients,
    PidGains,
    PidState,
    RatePid,
    pid_step,
    rate_pid_terms,
    saturate_int16,
)

ROLL = DEFAULT_RATE_GAINS["roll"]
DT = 0.002


def test_defaults_are_the_firmware_rate_gains():
    assert (ROLL.kp, ROLL.ki, ROLL.kd, ROLL.i_limit) == (250.0, 500.0, 2.5, 33.3)
    yaw = DEFAULT_RATE_GAINS["yaw"]
    assert (yaw.kp, yaw.ki, yaw.kd, yaw.i_limit) == (120.0, 16.7, 0.0, 166.7)
    assert DEFAULT_RATE_GAINS["pitch"] == ROLL


def test_two_steps_by_hand():
    # e = 10 - 4 = 6: P = 250*6, D = 2.5*(6-0)/0.002, integ = 6*0.002, I = 500*0.012
    terms, state = pid_step(ROLL, PidState.zero(), 10.0, 4.0, DT)
    assert terms.p == 1500.0
    assert terms.d == pytest.approx(7500.0, rel=1e-6)
    assert terms.i == pytest.approx(6.0, rel=1e-6)
    assert terms.output == pytest.approx(9006.0, rel=1e-6)
    assert state.prev_error == 6.0 and state.integ == pytest.approx(0.012, rel=1e-6)
    # e = 10 - 7 = 3: D = 2.5*(3-6)/0.002 = -3750 (on the error), integ = 0.018, I = 9
    terms, state = pid_step(ROLL, state, 10.0, 7.0, DT)
    assert terms.p == 750.0
    assert terms.d == pytest.approx(-3750.0, rel=1e-6)
    assert terms.i == pytest.approx(9.0, rel=1e-6)
    assert terms.output == pytest.approx(-2991.0, rel=1e-6)


def test_derivative_is_on_the_error_so_a_setpoint_step_kicks():
    state = PidState.zero()
    _, state = pid_step(ROLL, state, 0.0, 0.0, DT)
    terms, _ = pid_step(ROLL, state, 20.0, 0.0, DT)  # measurement unchanged, setpoint +20
    assert terms.d == pytest.approx(2.5 * 20.0 / DT, rel=1e-6)


def test_integral_clamps_the_integrated_error_at_ilimit():
    state = PidState.zero()
    for _ in range(40):  # e = 1000: integ grows by 2 per tick and hits 33.3 at tick 17
        terms, state = pid_step(ROLL, state, 1000.0, 0.0, DT)
    assert state.integ == pytest.approx(33.3, rel=1e-6)
    assert terms.i == pytest.approx(500.0 * 33.3, rel=1e-6)
    terms, state = pid_step(ROLL, state, -1.0, 0.0, DT)  # winds down at once: no hidden excess
    assert state.integ == pytest.approx(33.3 - 0.002, rel=1e-6)
    for _ in range(80):
        terms, state = pid_step(ROLL, state, -1000.0, 0.0, DT)
    assert state.integ == pytest.approx(-33.3, rel=1e-6)


def test_int16_saturation_and_truncation():
    assert saturate_int16(1e6) == 32767
    assert saturate_int16(-1e6) == -32767  # not -32768: the firmware negates it later
    assert saturate_int16(12.9) == 12
    assert saturate_int16(-12.9) == -12
    assert saturate_int16(float("nan")) == 0
    pid = RatePid()
    out = pid.step([1000.0, -1000.0, 0.0], [0.0, 0.0, 0.0])
    assert out.output[0] == 32767 and out.output[1] == -32767
    assert out.p[0] == 250000.0  # the terms themselves are not saturated
    vector = rate_pid_terms([[1000.0, -1000.0, 0.0]], [[0.0, 0.0, 0.0]])
    assert vector["output"][0].tolist() == [32767, -32767, 0]
    assert vector["raw_output"][0, 0] == pytest.approx(
        250000.0 + 2.5 * 1000.0 / 0.002 + 500.0 * 2.0, rel=1e-6
    )


def test_pitch_measures_minus_gyro_y():
    terms = RatePid().step([0.0, 10.0, 0.0], [0.0, 10.0, 0.0])
    assert terms.p[1] == 250.0 * 20.0  # e = 10 - (-10)
    terms = RatePid().step([0.0, 10.0, 0.0], [0.0, -10.0, 0.0])
    assert terms.p[1] == 0.0
    terms = RatePid().step([5.0, 0.0, 5.0], [1.0, 0.0, 1.0])
    assert terms.p[0] == 1000.0 and terms.p[2] == 120.0 * 4.0


def test_thrust_zero_resets_after_the_update():
    pid = RatePid()
    pid.step([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    first = pid.step([10.0, 0.0, 0.0], [0.0, 0.0, 0.0], thrust=0.0)
    assert first.i[0] == pytest.approx(500.0 * 0.04, rel=1e-6)  # two ticks integrated before the reset
    after = pid.step([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert after.i[0] == pytest.approx(500.0 * 0.02, rel=1e-6)  # one step from zero
    assert after.d[0] == pytest.approx(2.5 * 10.0 / DT, rel=1e-6)  # e_prev was reset to 0


def test_vectorised_equals_the_scalar_step_bit_for_bit():
    rng = np.random.default_rng(3)
    n = 600
    setpoint = (rng.normal(0, 40, (n, 3))).astype(np.float32)
    gyro = (rng.normal(0, 40, (n, 3))).astype(np.float32)
    reset = rng.random(n) < 0.05
    gains = dict(DEFAULT_RATE_GAINS)
    gains["roll"] = PidGains(250.0, 500.0, 2.5, 33.3, d_lpf_cutoff_hz=30.0, kff=0.1, output_limit=20000.0)
    vector = rate_pid_terms(setpoint, gyro, gains=gains, reset_mask=reset)
    pid = RatePid(gains=gains)
    for t in range(n):
        step = pid.step(setpoint[t].tolist(), gyro[t].tolist(), thrust=0.0 if reset[t] else 1.0)
        for k in range(3):
            assert np.float32(step.p[k]) == vector["p"][t, k]
            assert np.float32(step.i[k]) == vector["i"][t, k], (t, k)
            assert np.float32(step.d[k]) == vector["d"][t, k], (t, k)
            assert step.output[k] == vector["output"][t, k]


def test_lpf2p_passes_dc_and_attenuates_nyquist():
    lpf = Lpf2pCoefficients.design(500.0, 30.0)
    d1 = d2 = 0.0
    for _ in range(400):
        y, d1, d2 = lpf.apply(d1, d2, 1.0)
    assert y == pytest.approx(1.0, abs=1e-5)
    d1 = d2 = 0.0
    for k in range(400):
        y, d1, d2 = lpf.apply(d1, d2, (-1.0) ** k)
    assert abs(y) < 0.02


def test_a_long_log_replays_in_well_under_a_second():
    rng = np.random.default_rng(0)
    setpoint = rng.normal(0, 20, (13000, 3))
    gyro = rng.normal(0, 20, (13000, 3))
    start = time.perf_counter()
    terms = rate_pid_terms(setpoint, gyro)
    elapsed = time.perf_counter() - start
    assert terms["p"].shape == (13000, 3) and terms["output"].dtype == np.int16
    assert elapsed < 1.0, elapsed


def test_shape_errors_are_explained():
    with pytest.raises(ValueError, match=r"\[T, 3\]"):
        rate_pid_terms(np.zeros((5, 2)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="reset_mask"):
        rate_pid_terms(np.zeros((5, 3)), np.zeros((5, 3)), reset_mask=np.zeros(4, bool))
