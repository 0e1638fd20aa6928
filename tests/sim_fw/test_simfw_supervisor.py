"""Supervisor, commander priorities and watchdog, arming, emergency stop, tumble detection."""

from __future__ import annotations

import math

from simfw_helpers import Flight, take_off

from crazyflie_sim.firmware import supervisor as sv
from crazyflie_sim.firmware.crazyflie import EBUSY, SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.sim_time import run_until


def test_boot_auto_arms_and_can_fly():
    cf = SimCrazyflie()
    assert not cf.supervisor.can_fly
    assert run_until(cf, lambda: cf.supervisor.can_fly, 1.0)
    info = cf.supervisor_info
    assert info & 0x0002 and info & 0x0004 and info & 0x0008  # armed, auto-arm, can fly
    assert not info & 0x0010  # not flying


def test_without_auto_arm_motors_wait_for_the_arming_request():
    cf = SimCrazyflie(SimConfig(auto_arm=False))
    cf.advance(0.5)
    assert cf.supervisor.state == sv.PRE_FLIGHT_PASSED and cf.supervisor_info & 0x0001  # can be armed
    assert cf.hl_takeoff(1.0, 2.0) == EBUSY
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 0)
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 30000)
    cf.advance(0.2)
    assert max(cf.motor_commands) == 0
    assert cf.request_arming(True)
    assert run_until(cf, lambda: cf.supervisor.can_fly, 0.5)
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 30000)
    cf.advance(0.05)
    assert min(cf.motor_commands) > 0


def test_rpyt_thrust_is_locked_until_a_zero_thrust_setpoint():
    cf = SimCrazyflie()
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 40000)  # before anything else: priority "disabled" locks the thrust
    cf.advance(0.3)
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 40000)
    cf.advance(0.05)
    assert max(cf.motor_commands) == 0
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 0)
    cf.setpoint_rpyt(0.0, 0.0, 0.0, 40000)
    cf.advance(0.05)
    assert min(cf.motor_commands) > 30000


def test_watchdog_levels_out_then_locks_when_setpoints_stop():
    cf = SimCrazyflie(seed=2)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 1.0)
    for _ in range(100):  # 1 s of 100 Hz position setpoints, then silence
        cf.setpoint_position(0.0, 0.0, 1.0, 0.0)
        flight.run(0.01)
    assert cf.supervisor.state == sv.FLYING
    flight.run(0.6)
    assert cf.supervisor.state == sv.WARNING_LEVEL_OUT
    assert max(cf.motor_commands) > 0  # still flying, levelled
    flight.run(1.6)
    assert cf.supervisor.state == sv.LOCKED
    assert max(cf.motor_commands) == 0 and cf.supervisor_info & 0x0040


def test_notify_setpoint_stop_hands_control_back_to_the_high_level_commander():
    cf = SimCrazyflie(seed=6)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 1.0)
    for _ in range(50):
        cf.setpoint_position(0.3, 0.0, 1.0, 0.0)
        flight.run(0.01)
    # the low-level setpoints stopped the planner (firmware since 2023.07: crtpCommanderHighLevelStop):
    # neither active (0x100) nor disabled (0x400)
    assert not cf.supervisor_info & 0x0500
    cf.notify_setpoint_stop(0)
    assert cf.hl_go_to(0.3, 0.3, 1.0, 0.0, 2.0) == 0
    flight.run(4.0)
    assert cf.supervisor.state == sv.FLYING  # the planner's setpoints keep the watchdog fed
    x, y, z = flight.position()
    assert math.dist((x, y, z), (0.3, 0.3, 1.0)) < 0.05


def test_emergency_stop_cuts_the_motors_and_locks():
    cf = SimCrazyflie(seed=7)
    flight = Flight(cf)
    take_off(flight, 0.5, 1.5, 1.0)
    cf.emergency_stop()
    flight.run(0.1)
    assert cf.supervisor.state == sv.LOCKED
    assert max(cf.motor_commands) == 0
    flight.run(1.5)
    assert cf.true_state().on_ground and cf.true_state().position[2] == 0.0  # fell, no tunnelling


def test_tipped_over_airframe_is_detected_as_tumbled():
    cf = SimCrazyflie()
    cf.advance(0.3)
    with cf.lock:  # lay it on its side
        cf.body.qw, cf.body.qx = math.cos(math.pi / 4), math.sin(math.pi / 4)
    cf.advance(1.5)
    assert cf.supervisor.is_tumbled and cf.supervisor_info & 0x0020
    assert not cf.supervisor.can_fly
    assert abs(cf.true_state().attitude_deg[0] - 90.0) < 1.0  # it stays tipped


def test_velocity_and_hover_setpoints_fly():
    cf = SimCrazyflie(seed=10)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 2.0)
    x0 = flight.position()[0]
    for _ in range(150):  # 1.5 s at 0.4 m/s forward
        cf.setpoint_velocity_world(0.4, 0.0, 0.0, 0.0)
        flight.run(0.01)
    assert flight.position()[0] - x0 > 0.35
    for _ in range(200):  # hover: body-frame velocity 0, z 0.7 m, turning at 30 deg/s
        cf.setpoint_hover(0.0, 0.0, 30.0, 0.7)
        flight.run(0.01)
    state = cf.true_state()
    assert abs(state.position[2] - 0.7) < 0.08
    assert abs(state.velocity[0]) < 0.1 and state.rates_dps[2] > 20.0
