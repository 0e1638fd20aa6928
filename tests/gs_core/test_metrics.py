"""Metrics pinned on the authors' position tests, and on synthetic steps with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.flight.metrics import run_metrics, summarise
from groundstation.flight.position_test_csv import read_position_test
from groundstation.flight.runs import load_traces, read_run, write_run
from groundstation.flight.trace import Command, FlightTrace
from neurocf_common.errors import UserFacingError


def _published(shared_data, controller):
    directory = shared_data / "crazyflie-suite" / "position_tests"
    return [read_position_test(p) for p in sorted(directory.glob(f"{controller}_*.csv"))]


@pytest.mark.parametrize(
    ("controller", "rise", "overshoot", "rms_x", "rms_y"),
    [("pid", 1.89, 0.041, 0.0055, 0.0047), ("snn", 1.89, 0.036, 0.0083, 0.0079)],
)
def test_reproduces_the_published_medians(shared_data, controller, rise, overshoot, rms_x, rms_y):
    traces = _published(shared_data, controller)
    assert len(traces) == 5
    summary = summarise(traces)
    x, y, z = (summary["axes"][a] for a in "xyz")
    assert x["rise_s"] == pytest.approx(rise, rel=0.02)
    assert x["overshoot_m"] == pytest.approx(overshoot, rel=0.04)
    assert x["rms_hold_m"] == pytest.approx(rms_x, rel=0.04)
    assert y["rms_hold_m"] == pytest.approx(rms_y, rel=0.04)
    assert 0.02 < z["rms_hold_m"] < 0.035  # z sits about 3 cm above its target
    assert 2.5 < x["settling_s"] < 6.0


def test_reader_recovers_the_commands_and_drops_the_defects(shared_data):
    path = sorted((shared_data / "crazyflie-suite" / "position_tests").glob("pid_*.csv"))[0]
    trace = read_position_test(path)
    kinds = [c.kind for c in trace.commands]
    assert kinds[0] == "takeoff" and kinds[-1] == "land" and kinds.count("go_to") >= 2
    go_to = trace.commands[1]
    assert go_to.target[0] == pytest.approx(0.5, abs=1e-3)
    assert go_to.duration_s == pytest.approx(2.0, abs=0.1)
    assert trace.column("z").max() > 0.9
    lines = path.read_text().splitlines()
    assert len(trace.time_s) == len(lines) - 3  # header, zero row and truncated last line dropped


def _synthetic_step(overshoot=0.04, tau=0.3, noise=0.0, seed=0) -> FlightTrace:
    """x follows a 2 s ramp from 0 to 0.5 sent at t=5 with a damped overshoot, returned at t=15."""
    t = np.arange(0, 20, 0.01)
    s = np.clip((t - 5.0) / 2.0, 0, 1)
    ramp = 0.5 * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)
    after = np.clip(t - 7.0, 0, None)
    x = ramp + np.where(t > 7.0, overshoot * np.sin(after / tau) * np.exp(-after / (2 * tau)), 0.0)
    x = x + np.random.default_rng(seed).normal(0, noise, t.size)
    target_x = np.where(t < 15.0, ramp, 0.0)
    columns = {
        "target_x": target_x,
        "target_y": np.zeros_like(t),
        "target_z": np.ones_like(t),
        "x": np.where(t < 15.0, x, 0.0),
        "y": np.full_like(t, 0.003),
        "z": np.full_like(t, 1.03),
    }
    commands = [
        Command(0.0, "takeoff", (0.0, 0.0, 1.0), 2.0),
        Command(5.0, "go_to", (0.5, 0.0, 1.0), 2.0),
        Command(15.0, "go_to", (0.0, 0.0, 1.0), 2.0),
    ]
    return FlightTrace(t, columns, commands, controller="pid")


def test_synthetic_step_gives_known_values():
    metrics = run_metrics(_synthetic_step())
    x = metrics["x"]
    # the 1 % effect point of the 7th-order ramp is at s = 0.1296 (0.26 s); 90 % at s = 0.7151 (1.43 s)
    assert x.rise_s == pytest.approx(1.43 - 0.26, abs=0.03)
    assert 0.02 < x.overshoot_m < 0.04
    assert metrics["y"].rms_hold_m == pytest.approx(0.003, abs=1e-9)
    assert metrics["z"].rms_hold_m == pytest.approx(0.03, abs=1e-9)
    assert metrics["y"].rise_s is None


def test_failed_runs_are_counted_not_measured():
    good, bad = _synthetic_step(), _synthetic_step(overshoot=0.2)
    bad.failed, bad.failure = True, "geofence"
    summary = summarise([good, bad])
    assert summary["runs"] == 2 and summary["failed"] == 1
    assert summary["axes"]["x"]["overshoot_m"] == pytest.approx(run_metrics(good)["x"].overshoot_m)


def test_no_go_to_is_a_clear_error():
    trace = _synthetic_step()
    trace.commands = [c for c in trace.commands if c.kind != "go_to"]
    with pytest.raises(UserFacingError, match="no go_to"):
        run_metrics(trace)


def test_run_files_round_trip(tmp_path):
    trace = _synthetic_step()
    trace.columns["roll"] = np.full_like(trace.time_s, math.nan)
    path = write_run(tmp_path, 1, trace, sequence="paper-step")
    back = read_run(path)
    assert back.controller == "pid" and back.commands == trace.commands
    np.testing.assert_array_equal(back.column("x"), trace.column("x"))
    assert np.isnan(back.column("roll")).all()
    assert run_metrics(back) == run_metrics(trace)
    assert len(load_traces([tmp_path])) == 1


def test_bad_files_give_clear_errors(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(UserFacingError, match="empty.csv"):
        load_traces([empty])
    with pytest.raises(UserFacingError, match="does not exist"):
        load_traces([tmp_path / "missing.csv"])
