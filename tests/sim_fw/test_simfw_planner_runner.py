"""The planner's polynomial pieces, the clocks."""

from __future__ import annotations

import time

import pytest

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.planner import poly7_nojerk, poly_eval
from crazyflie_sim.sim_time import RealtimeRunner, SimClock, run_until
from crazyflie_sim.speed_bench import measure


def test_poly7_meets_its_boundary_conditions():
    c = poly7_nojerk(2.0, 0.1, 0.3, -0.2, 1.0, 0.0, 0.0)
    assert poly_eval(c, 0.0) == pytest.approx((0.1, 0.3, -0.2))
    assert poly_eval(c, 2.0) == pytest.approx((1.0, 0.0, 0.0), abs=1e-9)
    h = 1e-4  # jerk at the end is 0: the second derivative is flat there
    assert abs(poly_eval(c, 2.0)[2] - poly_eval(c, 2.0 - h)[2]) < 1e-6


def test_sim_clock_sleep_advances_the_simulator():
    cf = SimCrazyflie()
    clock = SimClock(cf)
    clock.sleep(0.25)
    assert clock.time() == pytest.approx(0.25)
    assert run_until(cf, lambda: cf.supervisor.can_fly, 1.0)
    assert not run_until(cf, lambda: False, 0.05)


def test_realtime_runner_follows_the_wall_clock():
    cf = SimCrazyflie()
    runner = RealtimeRunner(cf)
    start_sim = cf.time_s
    start = time.monotonic()
    with runner:
        time.sleep(0.5)
        cf.hl_takeoff(0.5, 1.0)  # commands from another thread interleave between ticks
        time.sleep(0.3)
    elapsed = time.monotonic() - start
    assert runner.error is None
    assert abs((cf.time_s - start_sim) - elapsed) < 0.15  # a drift of 2x would be 0.4 s


def test_bench_reports_faster_than_real_time():
    wall, cpu = measure(2.0)
    print(f"simulator speed: {wall:.1f} x real time (wall), {cpu:.1f} x (CPU)")
    assert cpu > 5.0 and wall > 0.0
