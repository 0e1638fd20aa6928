"""Estimator: extpos fusion and what cflib's reset_estimator waits for."""

from __future__ import annotations

from crazyflie_sim.firmware.crazyflie import SimCrazyflie


def _variances(cf: SimCrazyflie) -> list[float]:
    return [cf.variables.find_log(f"kalman.varP{a}").get() for a in "XYZ"]


def test_reset_estimation_variances_settle_below_0_001_within_a_second_with_extpos():
    cf = SimCrazyflie()
    cf.advance(0.2)
    cf.variables.find_param("kalman.resetEstimation").set(1)
    assert max(_variances(cf)) > 0.5  # reset to the initial variances
    assert cf.variables.find_param("kalman.resetEstimation").get() == 0  # the firmware clears the flag
    settled_at = None
    for k in range(100):  # 1 s of 100 Hz motion capture
        cf.extpos(0.0, 0.0, 0.0)
        cf.advance(0.01)
        if settled_at is None and max(_variances(cf)) < 0.001:
            settled_at = k * 0.01
    assert settled_at is not None and settled_at < 1.0
    assert max(_variances(cf)) < 0.001


def test_reset_estimation_settles_without_extpos_too():
    cf = SimCrazyflie()
    cf.variables.find_param("kalman.resetEstimation").set(1)
    cf.advance(1.0)
    assert max(_variances(cf)) < 0.001


def test_extpos_moves_the_estimate_towards_the_measurement():
    cf = SimCrazyflie()
    cf.advance(0.1)
    for _ in range(50):
        cf.extpos(0.2, -0.1, 0.0)  # the motion capture says the airframe stands elsewhere
        cf.advance(0.01)
    state = cf.estimator.state
    assert abs(state.x - 0.2) < 0.01 and abs(state.y + 0.1) < 0.01
    assert cf.true_state().position == (0.0, 0.0, 0.0)


def test_estimate_without_extpos_is_the_truth_plus_noise():
    cf = SimCrazyflie()
    cf.advance(0.5)
    x = cf.variables.find_log("stateEstimate.x").get()
    pitch = cf.variables.find_log("stateEstimate.pitch").get()
    assert x != 0.0 and abs(x) < 0.005
    assert abs(pitch) < 0.5
