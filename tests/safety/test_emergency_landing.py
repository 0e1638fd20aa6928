"""Emergencies in flight on the simulated Crazyflie (sim-fw, lock-step: every time below is simulated
time): the runner lands under supervision, inside the fence, and cuts the motors only near the ground,
unless the operator asks twice or the height is unknown and the timed landing is over."""

from __future__ import annotations

import pytest
from sim_lockstep import LockStepCrazyflie

from groundstation.flight import safety
from groundstation.flight.runner import FlightRunner
from groundstation.flight.sequence import parse_sequence
from neurocf_common.cancel import CancelToken

FENCE = {"x": [-1.0, 1.0], "y": [-1.0, 1.0], "z": [-0.1, 1.5]}
STOP_BELOW_M = 0.15


def _sequence(fence=FENCE):
    return parse_sequence(
        {
            "name": "climb",
            "controller": "pid",
            "safety": {"geofence": fence, "stop_below_m": STOP_BELOW_M},
            "steps": [
                {"takeoff": {"height": 1.0, "duration": 2.0}},
                {"hold": 4.0},
                {"go_to": {"x": 0.5, "y": 0.0, "z": 1.0, "duration": 2.0}},
                {"hold": 4.0},
                {"land": {"duration": 2.0}},
            ],
        },
        "climb.yaml",
    )


def _fly(cf: LockStepCrazyflie, sequence=None, cancel=None, cut=None):
    runner = FlightRunner(sequence or _sequence(), cf, cf, clock=cf, cancel=cancel, cut=cut)
    trace = runner.fly("pid")
    cf.on_step = None
    cf.sleep(1.0)  # what the Crazyflie does after the runner is done
    return trace


def _inside(cf: LockStepCrazyflie, fence=FENCE, after_s: float = 0.0) -> bool:
    return all(
        fence["x"][0] <= p[0] <= fence["x"][1] and fence["y"][0] <= p[1] <= fence["y"][1]
        for t, p, _ in cf.truth
        if t >= after_s
    )


def _assert_cut_on_the_ground(cf: LockStepCrazyflie) -> float:
    """The motors were cut once, near the ground, after a landing; returns the time of the cut."""
    assert cf.kinds().count("stop") == 1 and cf.kinds()[-1] == "stop"
    cut_s = cf.time_of("stop")
    assert cf.height_at(cut_s) < STOP_BELOW_M + 0.05, f"cut at z = {cf.height_at(cut_s):.2f} m"
    landed = [row for row in cf.truth if row[0] > cut_s + 0.5]
    assert landed and landed[-1][1][2] < 0.05 and not landed[-1][2]
    return cut_s


def test_the_sequence_flies_and_its_own_landing_is_cut_only_on_the_ground():
    cf = LockStepCrazyflie()
    trace = _fly(cf)
    assert not trace.failed, trace.failure
    cut_s = _assert_cut_on_the_ground(cf)
    assert cut_s - cf.time_of("land") >= 2.0 + safety.SETTLE_S - 0.02
    assert _inside(cf)


def test_an_abort_in_mid_climb_lands_inside_the_fence_and_cuts_near_the_ground():
    cf, cancel = LockStepCrazyflie(), CancelToken()
    takeoff_s: list[float] = []

    def abort_mid_climb(lockstep: LockStepCrazyflie) -> None:
        if "takeoff" in lockstep.kinds() and not cancel.cancelled:
            takeoff_s.append(lockstep.time_of("takeoff"))
            if lockstep.now() >= takeoff_s[0] + 1.5:
                cancel.cancel("SIGTERM")

    cf.on_step = abort_mid_climb
    trace = _fly(cf, cancel=cancel)
    assert trace.failed and "aborted" in trace.failure and "SIGTERM" in trace.failure
    land_s = cf.time_of("land")
    assert land_s == pytest.approx(takeoff_s[0] + 1.5, abs=0.03)
    height = cf.height_at(land_s)
    assert 0.3 < height < 0.9  # in mid-climb
    assert "go_to" not in cf.kinds()
    cut_s = _assert_cut_on_the_ground(cf)
    assert cut_s - land_s >= safety.land_duration(height) + safety.SETTLE_S - 0.05
    assert _inside(cf) and max(p[2] for _, p, _ in cf.truth) < FENCE["z"][1]


def test_a_fence_breach_in_mid_climb_lands_and_the_motors_run_until_near_the_ground():
    fence = {**FENCE, "z": [-0.1, 1.15]}  # the 1 m take-off fits (1.05 m with the margin)
    cf = LockStepCrazyflie()

    def gust_up(lockstep: LockStepCrazyflie) -> None:
        if "takeoff" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("takeoff") + 1.0:
            if lockstep.sim.disturbance.gust_end_s <= 0.0:
                lockstep.sim.set_disturbance(gust_force_n=(0.0, 0.0, 0.18), gust_duration_s=0.5)

    cf.on_step = gust_up
    trace = _fly(cf, _sequence(fence))
    assert trace.failed and "z = " in trace.failure and "outside the geofence" in trace.failure
    land_s = cf.time_of("land")
    assert cf.height_at(land_s) > fence["z"][1] - 0.05  # the breach was real, and seen at once
    assert max(p[2] for _, p, _ in cf.truth) < fence["z"][1] + 0.4
    _assert_cut_on_the_ground(cf)
    assert _inside(cf, fence)


def test_a_breach_through_a_wall_goes_back_inside_before_landing():
    cf = LockStepCrazyflie()

    def gust_sideways(lockstep: LockStepCrazyflie) -> None:
        if lockstep.kinds().count("go_to") == 1 and lockstep.now() >= lockstep.time_of("go_to") + 2.5:
            if lockstep.sim.disturbance.gust_end_s <= 0.0:
                lockstep.sim.set_disturbance(gust_force_n=(0.2, 0.0, 0.0), gust_duration_s=0.8)

    cf.on_step = gust_sideways
    trace = _fly(cf)
    assert trace.failed and "x = " in trace.failure and "outside the geofence" in trace.failure
    assert cf.kinds()[-3:] == ["go_to", "land", "stop"]
    back = cf.calls[-3][2]
    assert back[0] == pytest.approx(FENCE["x"][1] - safety.FENCE_MARGIN_M)
    _assert_cut_on_the_ground(cf)
    final = cf.truth[-1][1]
    assert FENCE["x"][0] <= final[0] <= FENCE["x"][1]  # landed inside the fence


def test_telemetry_lost_during_the_landing_lands_timed_then_cuts_after_the_bound():
    cf, cancel = LockStepCrazyflie(), CancelToken()

    def abort_then_go_blind(lockstep: LockStepCrazyflie) -> None:
        if "takeoff" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("takeoff") + 4.0:
            cancel.cancel("operator abort")
        if "land" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("land") + 0.5:
            lockstep.telemetry_on = False

    cf.on_step = abort_then_go_blind
    trace = _fly(cf, cancel=cancel)
    land_s, cut_s = cf.time_of("land"), cf.time_of("stop")
    planned = cf.calls[-2][2][1]
    assert planned == pytest.approx(safety.land_duration(cf.height_at(land_s)), abs=0.05)
    bound = planned + safety.SETTLE_S + safety.STALL_GRACE_S
    assert cut_s - land_s == pytest.approx(bound, abs=0.03)  # not before the timed landing is over
    assert "height unknown" in trace.failure
    assert cf.height_at(cut_s) < 0.05  # and by then it was down


def test_the_operator_asking_twice_cuts_at_any_height():
    cf, cancel, cut = LockStepCrazyflie(), CancelToken(), CancelToken()

    def twice(lockstep: LockStepCrazyflie) -> None:
        if "takeoff" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("takeoff") + 4.0:
            cancel.cancel("SIGINT")
        if "land" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("land") + 0.3:
            cut.cancel("SIGINT again")

    cf.on_step = twice
    trace = _fly(cf, cancel=cancel, cut=cut)
    assert cf.kinds()[-2:] == ["land", "stop"]
    assert cf.time_of("stop") - cf.time_of("land") == pytest.approx(0.3, abs=0.03)
    assert cf.height_at(cf.time_of("stop")) > 0.7
    assert "asked again" in trace.failure


def test_a_landing_the_commander_cannot_send_is_tried_again_and_never_cut_in_the_air():
    cf, cancel = LockStepCrazyflie(), CancelToken()

    def broken_land(absolute_height_m: float, duration_s: float) -> None:
        cf.calls.append(("land", cf.now(), (absolute_height_m, duration_s)))
        raise RuntimeError("radio glitch")

    def abort(lockstep: LockStepCrazyflie) -> None:
        if "takeoff" in lockstep.kinds() and lockstep.now() >= lockstep.time_of("takeoff") + 4.0:
            cancel.cancel("SIGTERM")

    cf.land, cf.on_step = broken_land, abort
    trace = _fly(cf, cancel=cancel)
    assert cf.kinds() == ["takeoff", "land", "land"]
    assert (
        "landing failed (RuntimeError: radio glitch)" in trace.failure and "motors not cut" in trace.failure
    )
    assert cf.truth[-1][1][2] > 0.8 and cf.truth[-1][2]  # still hovering, motors on: not dropped
