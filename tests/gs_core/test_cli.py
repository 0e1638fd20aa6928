"""The scan, fly and report commands end to end (fly against the in-process simulator)."""

from __future__ import annotations

import json

import pytest

from groundstation.cli import main
from groundstation.flight.runs import read_run

SHORT_STEP = """
name: short-step
controller: pid
position_source: {source}
steps:
  - {{takeoff: {{height: 0.5, duration: 1.0}}}}
  - {{hold: 1.0}}
  - {{go_to: {{x: 0.3, y: 0.0, z: 0.5, duration: 1.0}}, measure: true}}
  - {{hold: 2.5}}
  - {{land: {{duration: 1.0}}}}
"""


def test_report_json_has_the_documented_shape(shared_data, capsys, tmp_path):
    folder = shared_data / "crazyflie-suite" / "position_tests"
    figure = tmp_path / "figure.png"
    assert main(["report", *map(str, sorted(folder.glob("pid_*.csv"))), "--json", "--plot", str(figure)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["runs"] == 5 and result["failed"] == 0
    assert set(result["axes"]) == {"x", "y", "z"}
    assert set(result["axes"]["x"]) == {"rise_s", "overshoot_m", "settling_s", "rms_hold_m"}
    assert result["axes"]["x"]["rise_s"] == pytest.approx(1.89, rel=0.02)
    assert list(result["controllers"]) == ["pid"]
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 20_000


def test_report_text_compares_controllers_side_by_side(shared_data, capsys):
    assert main(["report", str(shared_data / "crazyflie-suite" / "position_tests")]) == 0
    out = capsys.readouterr().out
    header = out.splitlines()[0].split()
    assert header == ["SNN", "PID"] and "x overshoot (mm)" in out


def test_report_of_nothing_useful_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "notes.csv").write_text("a,b\n1,2\n")
    assert main(["report", str(tmp_path)]) == 2
    assert "is not a run CSV" in capsys.readouterr().err


def test_scan_json_lists_uris_and_notes(capsys):
    assert main(["scan", "--json", "--sim"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert "sim://0" in result["uris"] and isinstance(result["notes"], list)


def test_fly_against_the_simulator_records_a_measurable_run(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    sequence = tmp_path / "short.yaml"
    sequence.write_text(SHORT_STEP.format(source="sim"))
    out = tmp_path / "runs"
    code = main(
        ["fly", str(sequence), "--uri", "sim://0", "--controller", "pid", "--json", "--out", str(out)]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out)
    assert result["runs"] == 1 and result["failed"] == 0
    x = result["axes"]["x"]
    assert 0.3 < x["rise_s"] < 2.5 and x["rms_hold_m"] < 0.05
    trace = read_run(out / "run_001.csv")
    assert [c.kind for c in trace.commands] == ["takeoff", "go_to", "land", "stop"]
    assert trace.column("z").max() == pytest.approx(0.5, abs=0.1)  # ground truth of the simulator
    assert abs(trace.column("state_x")[-1] - trace.column("x")[-1]) < 0.1
    assert (out / "summary.json").is_file() and (out / "report.png").is_file()


def test_fly_snn_on_firmware_without_the_switch_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    sequence = tmp_path / "short.yaml"
    sequence.write_text(SHORT_STEP.format(source="onboard"))
    code = main(
        ["fly", str(sequence), "--uri", "sim://0", "--controller", "snn", "--controller-param", "no.such"]
    )
    assert code == 2
    assert "no parameter no.such" in capsys.readouterr().err
