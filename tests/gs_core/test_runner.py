"""The flight runner against a virtual-time stand-in: complete runs, safety, aborts, failures kept."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from gs_core_fakes import FakeCrazyflie, at_time

from groundstation.flight.metrics import run_metrics
from groundstation.flight.runner import FlightRunner
from groundstation.flight.sequence import SafetyLimits, load_sequence, parse_sequence, sequence_names
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError


def _fly(fake: FakeCrazyflie, sequence=None):
    sequence = sequence or load_sequence("paper-step")
    runner = FlightRunner(sequence, fake, fake, clock=fake)
    return runner, runner.fly("snn")


def test_paper_step_runs_to_the_end_and_is_measurable():
    fake = FakeCrazyflie()
    _, trace = _fly(fake)
    assert not trace.failed, trace.failure
    assert fake.kinds() == ["takeoff", "go_to", "go_to", "land", "stop"]
    go_to = fake.calls[1]
    assert go_to[2] == (0.5, 0.0, 1.0) and go_to[3] == 2.0
    assert go_to[1] == pytest.approx(5.0, abs=0.05)  # take-off 2 s + hold 3 s
    assert trace.time_s[-1] == pytest.approx(load_sequence("paper-step").duration_s + 0.5, abs=0.1)
    assert np.all(np.diff(trace.time_s) > 0)
    x = run_metrics(trace)["x"]
    assert 0.5 < x.rise_s < 3.0
    assert x.overshoot_m > 0.0  # damping 0.6 overshoots
    assert x.rms_hold_m < 0.005
    assert trace.column("target_x").max() == pytest.approx(0.5, abs=1e-6)


def test_a_plan_outside_the_fence_never_takes_off():
    sequence = load_sequence("paper-step")
    fenced = replace(
        sequence, safety=replace(sequence.safety, geofence={"x": (-1, 0.3), "y": (-1, 1), "z": (-1, 2)})
    )
    fake = FakeCrazyflie()
    _, trace = _fly(fake, fenced)
    assert trace.failed and "not taking off" in trace.failure and "step 3 (go_to)" in trace.failure
    assert fake.kinds() == []


def test_geofence_breach_goes_back_inside_lands_and_marks_the_run_failed():
    fake = FakeCrazyflie()
    at_time(fake, 9.0, lambda f: f.position.__setitem__(0, 1.6))  # pushed through the x = 1.5 wall
    _, trace = _fly(fake)
    assert trace.failed and "geofence" in trace.failure
    assert fake.kinds()[-3:] == ["go_to", "land", "stop"]
    back = fake.calls[-3][2]
    assert back[0] == pytest.approx(1.4) and back[2] == pytest.approx(1.0, abs=0.1)
    assert fake.position[2] < 0.15  # cut on the ground


def test_abort_lands_and_a_second_abort_stops_at_once():
    fake, cancel, cut = FakeCrazyflie(), CancelToken(), CancelToken()
    runner = FlightRunner(load_sequence("paper-step"), fake, fake, clock=fake, cancel=cancel, cut=cut)
    at_time(fake, 6.0, lambda _f: cancel.cancel("test abort"))
    trace = runner.fly("pid")
    assert trace.failed and "aborted" in trace.failure and "test abort" in trace.failure
    assert fake.kinds()[-2:] == ["land", "stop"]
    land_time, stop_time = fake.calls[-2][1], fake.calls[-1][1]
    assert stop_time - land_time > 2.0  # landed from 1 m before stopping

    fake, cancel, cut = FakeCrazyflie(), CancelToken(), CancelToken()
    runner = FlightRunner(load_sequence("paper-step"), fake, fake, clock=fake, cancel=cancel, cut=cut)
    at_time(
        fake, 6.0, lambda _f: (cancel.cancel("abort"), at_time(fake, 6.5, lambda _g: cut.cancel("again")))
    )
    trace = runner.fly("pid")
    assert fake.kinds()[-2:] == ["land", "stop"]
    assert fake.calls[-1][1] - fake.calls[-2][1] < 1.0


def test_tilt_stops_and_low_battery_lands():
    fake = FakeCrazyflie()
    at_time(fake, 4.0, lambda f: setattr(f, "tilt_deg", 80.0))
    _, trace = _fly(fake)
    assert trace.failed and "tilt" in trace.failure
    assert fake.kinds()[-1] == "stop" and "land" not in fake.kinds()

    fake = FakeCrazyflie()
    at_time(fake, 4.0, lambda f: f.battery(3.0))
    _, trace = _fly(fake)
    assert trace.failed and "battery" in trace.failure and fake.kinds()[-2:] == ["land", "stop"]


def test_link_loss_and_telemetry_stall_end_the_run():
    fake = FakeCrazyflie()
    at_time(fake, 4.0, lambda f: f.lose_link())
    _, trace = _fly(fake)
    assert trace.failed and "link lost" in trace.failure
    assert fake.kinds()[-1] == "stop"

    fake = FakeCrazyflie()
    at_time(fake, 4.0, lambda f: setattr(f, "telemetry_on", False))
    _, trace = _fly(fake)
    assert trace.failed and "no telemetry" in trace.failure
    assert fake.kinds()[-2:] == ["land", "stop"]


def test_a_commander_error_is_kept_as_a_failed_run():
    fake = FakeCrazyflie()
    fake.fail_on = "go_to"
    _, trace = _fly(fake)
    assert trace.failed and "radio glitch" in trace.failure
    assert fake.kinds()[-1] == "stop"
    assert len(trace.time_s) > 100


def test_no_telemetry_means_no_take_off():
    fake = FakeCrazyflie()
    fake.telemetry_on = False
    _, trace = _fly(fake)
    assert trace.failed and "not taking off" in trace.failure
    assert fake.kinds() == []


def test_sequences_parse_and_bad_ones_say_why():
    assert {"paper-step", "hover"} <= set(sequence_names())
    paper = load_sequence("paper-step")
    assert [s.kind for s in paper.steps] == ["takeoff", "hold", "go_to", "hold", "go_to", "hold", "land"]
    assert paper.steps[2].measure and paper.steps[3].duration_s == 8.0
    assert paper.safety == SafetyLimits()
    good = {"name": "t", "steps": [{"takeoff": {"height": 1, "duration": 2}}, {"land": {"duration": 2}}]}
    assert parse_sequence(good, "t.yaml").controller == "snn"
    cases = [
        ({**good, "controller": "lqr"}, "controller"),
        ({**good, "steps": [{"hold": 2}]}, "first step"),
        ({**good, "steps": [{"takeoff": {"height": 1}}, {"land": {"duration": 2}}]}, "takeoff.duration"),
        (
            {
                **good,
                "steps": [{"takeoff": {"height": 1, "duration": 2}}, {"fly": 1}, {"land": {"duration": 2}}],
            },
            "step 2",
        ),
        ({**good, "safety": {"geofence": {"x": [1, -1]}}}, "geofence"),
        ({**good, "colour": "red"}, "unknown keys colour"),
    ]
    for data, message in cases:
        with pytest.raises(UserFacingError, match=message):
            parse_sequence(data, "t.yaml")
    with pytest.raises(UserFacingError, match="no sequence preset 'nope'"):
        load_sequence("nope")


def test_csv_replay_sends_positions_when_their_time_comes(tmp_path):
    from groundstation.flight.position_feeds import CsvReplay

    class ExtPos:
        def __init__(self):
            self.sent = []

        def send_extpos(self, x, y, z):
            self.sent.append((x, y, z))

    class Cf:
        extpos = ExtPos()

    fake = FakeCrazyflie()
    path = tmp_path / "replay.csv"
    path.write_text("time_s,x,y,z\n0.0,0,0,0\n0.5,0.1,0,0.2\n1.0,0.2,0,0.4\n")
    replay = CsvReplay(path, Cf, fake)
    assert replay() == (0.0, 0.0, 0.0)
    fake.sleep(0.6)
    assert replay() == (0.1, 0.0, 0.2) and len(Cf.extpos.sent) == 2
    path.write_text("t,x\n1,2\n")
    with pytest.raises(UserFacingError, match="needs numeric columns time_s,x,y,z"):
        CsvReplay(path, Cf, fake)


def test_ctrl_c_without_a_handler_still_lands_and_keeps_the_run():
    fake = FakeCrazyflie()

    def interrupt(_fake):
        raise KeyboardInterrupt

    at_time(fake, 6.0, interrupt)
    _, trace = _fly(fake)
    assert trace.failed and "interrupted" in trace.failure
    assert fake.kinds()[-2:] == ["land", "stop"]
