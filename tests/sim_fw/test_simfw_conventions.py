"""Sign conventions end to end: rate setpoints, the rate loop's -gyro.y, the mixer, the physics."""

from __future__ import annotations

import pytest
from simfw_helpers import Flight, take_off

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.mixer import legacy_mix


@pytest.mark.parametrize(
    ("rates", "gyro_index", "sign", "ticks"),
    [((40.0, 0.0, 0.0), 0, 1.0, 15), ((0.0, 40.0, 0.0), 1, -1.0, 15), ((0.0, 0.0, 40.0), 2, 1.0, 50)],
)
def test_a_positive_rate_setpoint_turns_the_airframe_the_firmware_way(rates, gyro_index, sign, ticks):
    cf = SimCrazyflie(seed=12)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 1.0)
    thrust = int(cf.controller.actuator_thrust)
    readings = []
    for _ in range(ticks):  # manual setpoints in rate mode (yaw has little authority: slower)
        cf.setpoint_manual(rates[0], rates[1], rates[2], thrust, 1)
        flight.run(0.01)
        readings.append(cf.gyro[gyro_index])
    assert sign * sum(readings[-5:]) / 5 > 25.0  # pitch rate is measured as -gyro.y


def test_legacy_mixer_directions():
    base = legacy_mix(30000, 0, 0, 0)
    roll = legacy_mix(30000, 2000, 0, 0)
    pitch = legacy_mix(30000, 0, 2000, 0)
    yaw = legacy_mix(30000, 0, 0, 1000)
    assert base == (30000,) * 4
    assert roll == (29000, 29000, 31000, 31000)  # M3, M4 (left side) up
    assert pitch == (31000, 29000, 29000, 31000)  # M1, M4 (front) up: nose up
    assert yaw == (31000, 29000, 31000, 29000)


def test_cflib_pitch_forward_flies_forward():
    """cflib's send_setpoint(roll, pitch, ...) packs -pitch; the packet's pitch is the legacy attitude
    (positive nose up), so cflib's positive pitch (packet value negative) tilts the nose down: +x."""
    cf = SimCrazyflie(seed=13)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 1.0)
    x0, y0, _ = flight.position()
    thrust = int(cf.controller.actuator_thrust) + 1500
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 0)
    for _ in range(50):
        cf.setpoint_rpyt(5.0, -5.0, 0.0, thrust)  # cflib: send_setpoint(roll=5, pitch=5, ...)
        flight.run(0.01)
    x, y, _ = flight.position()
    assert x - x0 > 0.05  # forward
    assert y - y0 < -0.05  # positive roll: right wing down, towards -y
