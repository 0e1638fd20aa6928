"""Replay on a synthetic usdlog (no shared data needed): columns, exact values, yaw, bad logs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from groundstation.cli import main
from training.data.usdlog import fixed_frequency_event, write_usdlog
from training.snn.blob import write_blob
from training.snn.reference import run

VARIABLES = [
    "gyro.x",
    "gyro.y",
    "gyro.z",
    "controller.rollRate",
    "controller.pitchRate",
    "controller.yawRate",
]


@pytest.fixture
def usdlog(tmp_path, make_inputs):
    setpoint, measured = make_inputs(300, seed=5)
    gyro = measured * np.array([1, -1, 1], np.float32)
    columns = {"timestamp_us": 1_000_000 + 2000 * np.arange(300, dtype=np.int64) + 7}
    for k, name in enumerate(VARIABLES[:3]):
        columns[name] = gyro[:, k]
    for k, name in enumerate(VARIABLES[3:]):
        columns[name] = setpoint[:, k]
    path = tmp_path / "log00"
    write_usdlog(path, [fixed_frequency_event([(v, "f") for v in VARIABLES])], {"fixedFrequency": columns})
    return path, setpoint, measured


def test_replay_writes_exact_values_and_yaw(usdlog, tmp_path, make_params):
    path, setpoint, measured = usdlog
    params = make_params(seed=12)
    blob = tmp_path / "m.snnw"
    blob.write_bytes(write_blob(params))
    out = tmp_path / "out.csv"
    assert main(["replay", "--model", str(blob), "--log", str(path), "--out", str(out)]) == 0
    rows = list(csv.reader(out.open()))
    assert rows[0][-5:] == ["gyro_z", "yaw_rate_sp", "yaw_p", "yaw_i", "yaw_d"] and len(rows) == 301
    assert rows[1][1] == "1000.007" and rows[2][1] == "1002.007"
    terms = run(params, setpoint, measured).terms
    values = np.array([[np.float32(x) for x in row[6:12] + row[14:17]] for row in rows[1:]], dtype=np.float32)
    expected = np.concatenate([terms[:, :2].reshape(300, 6), terms[:, 2]], axis=1)
    assert np.array_equal(values.view(np.uint32), expected.view(np.uint32))  # %.9g round-trips the bits
    assert [np.float32(x) for x in (rows[5][3], rows[5][12])] == [np.float32(-measured[4, 1]), measured[4, 2]]


def test_two_axis_model_omits_yaw_and_pid_replays(usdlog, tmp_path, make_params):
    path, _, _ = usdlog
    blob = tmp_path / "two.snnw"
    blob.write_bytes(write_blob(make_params(seed=1, n_sets=1, axis_mask=0b011)))
    out = tmp_path / "two.csv"
    assert main(["replay", "--model", str(blob), "--log", str(path), "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0].endswith("pitch_p,pitch_i,pitch_d")
    assert main(["replay", "--model", "pid:kp=1,ki=0,kd=0", "--log", str(path), "--out", str(out)]) == 0
    rows = list(csv.reader(out.open()))
    error = np.float32(np.float32(rows[1][4]) - np.float32(rows[1][2]))  # roll: setpoint − gyro.x, kp = 1
    assert np.float32(rows[1][6]) == error


def test_internal_trace_shape(usdlog, tmp_path, make_params, capsys):
    path, _, _ = usdlog
    blob = tmp_path / "m.snnw"
    blob.write_bytes(write_blob(make_params(seed=2)))
    internal = tmp_path / "internal.csv"
    args = ["replay", "--model", str(blob), "--log", str(path), "--out", str(tmp_path / "o.csv")]
    assert main([*args, "--internal", str(internal), "--internal-axis", "yaw", "--internal-steps", "20"]) == 0
    rows = list(csv.reader(internal.open()))
    assert len(rows) == 21 and [len(c) for c in rows[1][2:8]] == [8, 8, 16, 8, 8, 16]
    assert set("".join(rows[1][2:8])) <= {"0", "1"}
    assert (
        main(
            [
                "replay",
                "--model",
                "pid",
                "--log",
                str(path),
                "--out",
                str(tmp_path / "p.csv"),
                "--internal",
                str(internal),
            ]
        )
        == 2
    )
    assert "needs a spiking model" in capsys.readouterr().err


def test_unreadable_logs_are_reported(tmp_path, capsys):
    empty = tmp_path / "log09"
    empty.write_bytes(b"")
    assert main(["replay", "--model", "pid", "--log", str(empty), "--out", str(tmp_path / "x.csv")]) == 2
    assert "empty file" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()
