"""Gusts, a mass change, the physics' own consistency, the console and the app channel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from simfw_helpers import Flight, take_off

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.physics import PROPELLERS, available_thrust, motor_ratio
from neurocf_common.errors import UserFacingError


def test_gust_pushes_then_the_position_loop_recovers():
    cf = SimCrazyflie(seed=8)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 2.0)
    cf.set_disturbance(gust_force_n=(0.02, 0.0, 0.0), gust_duration_s=0.5)  # 2 g-cm of push
    flight.rows.clear()
    flight.run(4.0)
    a = flight.array()
    assert a[:, 1].max() > 0.05  # it was blown downwind
    assert abs(a[-1, 1]) < 0.02  # and came back


def test_added_mass_is_carried_by_the_integrators():
    cf = SimCrazyflie(seed=8)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 4.0)
    thrust_before = cf.controller.actuator_thrust
    cf.set_disturbance(extra_mass_kg=0.004)
    flight.run(6.0)
    assert cf.controller.actuator_thrust > thrust_before + 3000
    assert abs(flight.position()[2] - 1.0) < 0.05


def test_deck_and_propellers_change_the_airframe():
    assert SimConfig().physics().mass == 0.029
    assert math.isclose(SimConfig(teensy_deck=True).physics().mass, 0.035)
    assert SimConfig(propellers="upgrade").physics().mass == 0.0325
    assert (
        SimConfig(propellers="plus").physics().propellers.thrust2torque < PROPELLERS["legacy"].thrust2torque
    )


def test_motor_ratio_inverts_the_thrust_curve():
    prop = PROPELLERS["legacy"]
    vbat = 3.9
    ratio = motor_ratio(prop, 40000, vbat)
    volts = ratio / 65535 * vbat
    assert math.isclose(available_thrust(prop, volts), 40000 / 65535 * prop.thrust_max, rel_tol=1e-3)
    assert motor_ratio(prop, 1000, vbat) == 0  # below THRUST_MIN the motor is off


def test_hover_thrust_matches_weight():
    cf = SimCrazyflie(seed=8)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 8.0)
    total = sum(cf.true_state().motor_thrust_n)
    assert math.isclose(total, cf.physics.mass * 9.81, rel_tol=0.03)
    assert 2.9 < cf.variables.find_log("pm.vbat").get() < 4.2


def test_console_banner_and_app_channel_hook():
    cf = SimCrazyflie()
    lines = cf.console_lines()
    assert any("Crazyflie 2.1 is up and running" in line for line in lines)
    assert cf.console_lines() == []  # only new text
    sent: list[bytes] = []
    cf.appchannel_sink = sent.append
    cf.appchannel_receive(b"ping")  # no app: nothing answers
    cf.app = lambda data: data[::-1]
    cf.appchannel_receive(b"ping")
    assert sent == [b"gnip"]


def test_extpose_fuses_position():
    cf = SimCrazyflie()
    cf.advance(0.1)
    for _ in range(30):
        cf.extpose(0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 1.0)
        cf.advance(0.01)
    state = cf.estimator.state
    assert np.allclose((state.x, state.y), (0.1, 0.2), atol=0.01)


def test_non_finite_commands_are_ignored_with_a_console_line():
    cf = SimCrazyflie()
    cf.advance(0.3)
    cf.console_lines()
    assert cf.hl_go_to(float("nan"), 0.0, 1.0, 0.0, 2.0) == 22
    cf.setpoint_position(0.0, float("inf"), 1.0, 0.0)
    cf.extpos(float("nan"), 0.0, 0.0)
    cf.advance(0.1)
    lines = cf.console_lines()
    assert sum("non-finite" in line for line in lines) == 3
    assert all(math.isfinite(v) for v in cf.true_state().position)


def test_bad_config_is_a_clear_error():
    with pytest.raises(UserFacingError, match="propellers must be one of"):
        SimCrazyflie(SimConfig(propellers="carbon"))
