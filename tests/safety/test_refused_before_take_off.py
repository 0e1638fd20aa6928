"""Bad sequences are refused by ``groundstation fly`` before anything connects, in one line that names
the step (index and kind) and the bound; and ``main()``'s one error path for everything else."""

from __future__ import annotations

import errno
import textwrap

import pytest

from groundstation import cli
from groundstation.cli import flight_cmds, main

GOOD_STEPS = """\
steps:
  - {takeoff: {height: 1.0, duration: 2.0}}
  - {go_to: {x: 0.5, y: 0.0, z: 1.0, duration: 2.0}}
  - {land: {duration: 2.0}}
"""

# (what, sequence YAML, words the one line must hold)
REFUSED = [
    (
        "50 m take-off",
        "steps: [{takeoff: {height: 50, duration: 2.0}}, {land: {duration: 2.0}}]\n",
        ["step 1 (takeoff)", "takeoff.height", "[0.1, 10]", "50"],
    ),
    (
        "take-off above the fence",
        "steps: [{takeoff: {height: 5, duration: 4.0}}, {land: {duration: 4.0}}]\n",
        ["step 1 (takeoff)", "take-off height", "z = 5 m", "geofence z [-0.1, 2]", "margin"],
    ),
    (
        "10 km waypoint",
        GOOD_STEPS.replace("x: 0.5", "x: 10000"),
        ["step 2 (go_to)", "target", "x = 10000 m", "geofence x [-1.5, 1.5]", "0.1 m margin"],
    ),
    (
        "waypoint outside a tighter fence",
        "safety: {geofence: {x: [-0.5, 0.5]}}\n" + GOOD_STEPS,
        ["step 2 (go_to)", "x = 0.5 m", "[-0.4, 0.4]"],
    ),
    ("NaN go_to", GOOD_STEPS.replace("y: 0.0", "y: .nan"), ["step 2 (go_to)", "go_to.y", "finite"]),
    (
        "infinite duration",
        GOOD_STEPS.replace("{land: {duration: 2.0}}", "{land: {duration: .inf}}"),
        ["step 3 (land)", "land.duration", "finite"],
    ),
    ("NaN geofence", "safety: {geofence: {x: [.nan, 1]}}\n" + GOOD_STEPS, ["geofence.x low", "finite"]),
    ("geofence not a mapping", 'safety: {geofence: "x"}\n' + GOOD_STEPS, ["safety.geofence", "mapping"]),
    ("empty fence", "safety: {geofence: {z: [1, 1]}}\n" + GOOD_STEPS, ["geofence.z", "low < high"]),
    (
        "fence without the take-off point",
        "safety: {geofence: {x: [0.2, 1.0]}}\n" + GOOD_STEPS,
        ["take-off point x = 0 m", "[0.3, 0.9]"],
    ),
    ("battery floor 99 V", "safety: {battery_floor_v: 99}\n" + GOOD_STEPS, ["battery_floor_v", "[3, 4.2]"]),
    ("negative tilt", "safety: {max_tilt_deg: -1}\n" + GOOD_STEPS, ["max_tilt_deg", "[5, 80]", "-1"]),
    (
        "negative telemetry timeout",
        "safety: {telemetry_timeout_s: -1}\n" + GOOD_STEPS,
        ["telemetry_timeout_s", "[0.1, 10]"],
    ),
    (
        'measure: "no"',
        GOOD_STEPS.replace("duration: 2.0}}\n  - {land", 'duration: 2.0}, measure: "no"}\n  - {land'),
        ["step 2 (go_to)", "measure", "true or false", "'no'"],
    ),
    (
        "too fast",
        "steps: [{takeoff: {height: 1.5, duration: 0.5}}, {land: {duration: 2.0}}]\n",
        ["step 1 (takeoff)", "planned speed", "2 m/s"],
    ),
    ("link_loss stop", "safety: {link_loss: stop}\n" + GOOD_STEPS, ["link_loss must be land"]),
    ("string number", "repetitions: '3'\n" + GOOD_STEPS, ["repetitions", "whole number"]),
]


@pytest.fixture
def no_connection(monkeypatch):
    """``connect`` that fails the test if it is ever reached."""
    attempts: list[str] = []

    def connect(uri, *args, **kwargs):
        attempts.append(uri)
        raise AssertionError(f"fly connected to {uri} with a sequence it should have refused")

    monkeypatch.setattr(flight_cmds, "connect", connect)
    return attempts


def _fly(path, capsys, *extra) -> tuple[int, list[str]]:
    code = main(["fly", str(path), "--uri", "sim://0", "--controller", "pid", *extra])
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(("what", "text", "words"), REFUSED, ids=[case[0] for case in REFUSED])
def test_a_bad_sequence_is_refused_in_one_line_before_connecting(
    what, text, words, tmp_path, capsys, no_connection
):
    path = tmp_path / "seq.yaml"
    path.write_text("name: bad\n" + text, encoding="utf-8")
    code, lines = _fly(path, capsys, "--out", str(tmp_path / "out"))
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("error: ") and str(path) in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert no_connection == []
    assert not (tmp_path / "out").exists()


def test_the_good_sequence_reaches_the_connection(tmp_path, capsys, no_connection, monkeypatch):
    monkeypatch.setattr(cli, "traceback_dir", lambda: tmp_path / "tracebacks")
    path = tmp_path / "seq.yaml"
    path.write_text("name: good\n" + GOOD_STEPS, encoding="utf-8")
    code, lines = _fly(path, capsys)  # the stand-in's AssertionError is, to main(), a bug
    assert code == 3 and "should have refused" in lines[-1]
    assert no_connection == ["sim://0"]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("name: t\n".encode("utf-16"), "UTF-8"),
        (bytes(range(256)), "UTF-8"),
        (b"name: [unclosed\n", "not valid YAML"),
    ],
    ids=["utf-16", "binary", "broken yaml"],
)
def test_a_sequence_file_that_is_not_yaml_text_is_one_line(content, words, tmp_path, capsys, no_connection):
    path = tmp_path / "seq.yaml"
    path.write_bytes(content)
    code, lines = _fly(path, capsys)
    assert code == 2 and len(lines) == 1 and words in lines[0], lines


def test_a_log_config_with_a_string_for_a_boolean_is_refused_before_connecting(
    tmp_path, capsys, no_connection
):
    config = tmp_path / "log.yaml"
    config.write_text(
        textwrap.dedent(
            """\
            name: t
            period_ms: 10
            variables:
              - stateEstimate.z
              - {name: snn_pid.rollrate_p, optional: "no"}
            """
        ),
        encoding="utf-8",
    )
    code, lines = _fly("hover", capsys, "--log-config", str(config))
    assert code == 2 and len(lines) == 1, lines
    assert "snn_pid.rollrate_p" in lines[0] and "'optional' must be true or false" in lines[0]


def test_an_unwritable_out_is_refused_before_connecting(tmp_path, capsys, no_connection):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, lines = _fly("hover", capsys, "--out", str(blocker / "runs"))
    assert code == 2 and len(lines) == 1 and "--out" in lines[0] and "not a directory" in lines[0], lines


# ------------------------------------------------------------------------------------ main()'s error path
def _failing(monkeypatch, exc: BaseException) -> None:
    def handler(_args):
        raise exc

    monkeypatch.setattr(flight_cmds, "_report", handler)


def test_an_expected_failure_is_one_line_with_the_file_and_the_remedy(monkeypatch, capsys):
    _failing(monkeypatch, OSError(errno.ENOSPC, "No space left on device", "/data/run_001.csv"))
    assert main(["report", "x.csv"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert (
        line == "error: /data/run_001.csv: No space left on device; free some space or choose another output"
    )


def test_an_unexpected_failure_is_one_line_and_a_saved_traceback(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(cli, "traceback_dir", lambda: tmp_path / "tracebacks")
    _failing(monkeypatch, RuntimeError("a bug"))
    assert main(["report", "x.csv"]) == 3
    (line,) = capsys.readouterr().err.strip().splitlines()
    (saved,) = (tmp_path / "tracebacks").iterdir()
    assert "unexpected RuntimeError: a bug" in line and str(saved) in line and "--debug" in line
    text = saved.read_text()
    assert "Traceback (most recent call last)" in text and "RuntimeError: a bug" in text

    _failing(monkeypatch, RuntimeError("a bug"))
    assert main(["--debug", "report", "x.csv"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and err.strip().splitlines()[-1].startswith("error:")
