"""Closed-loop flights with the stock PID: hover, the high-level commander, the paper's position step,
integral action against a torque offset, determinism."""

from __future__ import annotations

import numpy as np
from simfw_helpers import Flight, paper_position_step, take_off

from crazyflie_sim.firmware import supervisor as sv
from crazyflie_sim.firmware.crazyflie import SimCrazyflie


def test_hover_at_one_metre_holds_position_with_extpos():
    cf = SimCrazyflie(seed=3)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 6.0)  # the z integrators settle slowly after take-off, as on the real one
    flight.rows.clear()
    flight.run(5.0)
    a = flight.array()
    rms_xy = np.sqrt(np.mean(a[:, 1] ** 2 + a[:, 2] ** 2))
    assert abs(a[:, 3].mean() - 1.0) < 0.03
    assert a[:, 3].std() < 0.01
    assert rms_xy < 0.01, f"hover RMS {rms_xy * 1000:.1f} mm"
    assert np.abs(a[:, 4:6]).max() < 5.0  # roll and pitch stay small
    assert cf.supervisor.state == sv.FLYING


def test_high_level_commander_takeoff_goto_land_within_5_cm():
    cf = SimCrazyflie(seed=4)
    flight = Flight(cf)
    take_off(flight, 0.8, 2.0, 6.0)  # the z integrators wind up on the floor: a slow overshoot
    assert np.linalg.norm(np.subtract(flight.position(), (0, 0, 0.8))) < 0.05
    assert cf.hl_go_to(0.6, -0.4, 1.2, 0.0, 3.0) == 0
    flight.run(5.0)
    assert np.linalg.norm(np.subtract(flight.position(), (0.6, -0.4, 1.2))) < 0.05
    assert cf.hl_go_to(-0.2, 0.1, 0.0, 0.0, 2.0, relative=True) == 0  # relative to the current goal
    flight.run(4.0)
    assert np.linalg.norm(np.subtract(flight.position(), (0.4, -0.3, 1.2))) < 0.05
    assert cf.hl_land(0.0, 3.0) == 0
    flight.run(5.0)
    x, y, z = flight.position()
    assert z < 0.01 and np.hypot(x - 0.4, y + 0.3) < 0.05
    assert cf.true_state().on_ground
    assert max(cf.motor_commands) == 0  # the planner ended the landing: the null setpoint stops the motors


def test_paper_position_step_figures():
    m = paper_position_step(seed=0)
    print("paper position step (sim, stock PID):", {k: round(v, 4) for k, v in m.items()})
    # the real flights (motion capture, medians): rise 1.89 s, overshoot 41 mm, hold RMS 5.5 / 4.7 mm
    assert 1.6 < m["rise_s"] < 2.4
    assert -5.0 < m["overshoot_mm"] < 80.0
    assert m["hold_rms_x_mm"] < 15.0 and m["hold_rms_y_mm"] < 15.0
    assert m["final_z"] < 0.01 and m["final_xy_err"] < 0.05


def test_constant_torque_offset_is_rejected_by_the_integral_term():
    cf = SimCrazyflie(seed=5)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 2.0)
    i_before = cf.variables.find_log("pid_rate.roll_outI").get()
    cf.set_disturbance(torque_nm=(2e-4, 0.0, 0.0))  # about 20 % of the roll authority at hover
    flight.rows.clear()
    flight.run(4.0)
    a = flight.array()
    i_after = cf.variables.find_log("pid_rate.roll_outI").get()
    # the I term now carries the offset: the mixer needs d * dm = 2e-4 N m, i.e. a large negative roll command
    assert i_after < i_before - 1000.0
    last = a[a[:, 0] > a[-1, 0] - 1.5]
    assert np.abs(last[:, 4]).max() < 2.0  # roll holds level
    assert np.sqrt(np.mean(last[:, 1] ** 2 + last[:, 2] ** 2)) < 0.05


def test_same_seed_same_trajectory_and_different_seed_differs():
    def fly(seed: int) -> np.ndarray:
        cf = SimCrazyflie(seed=seed)
        flight = Flight(cf)
        take_off(flight, 1.0, 1.5, 1.0)
        return flight.array()

    first, second, other = fly(11), fly(11), fly(12)
    assert np.array_equal(first, second)
    assert not np.array_equal(first, other)
