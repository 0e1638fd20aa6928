"""The C++ core, fed the logs' f32 values directly, reproduces the authors' golden traces bit for bit
(GOLDEN.md: log07 of the SNN flights, log03 of the PID flights, and the roll internals of log07)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from deck_test_helpers import f32_lines, run_replay

pytestmark = pytest.mark.shared_data
TERMS = ["roll_p", "roll_i", "roll_d", "pitch_p", "pitch_i", "pitch_d"]


def golden_rows(shared_data, name):
    with open(shared_data / "tinysnn" / name, newline="") as f:
        return list(csv.DictReader(f))


def golden_inputs(rows):
    f32 = np.float32
    gx = np.array([f32(r["gyro_x"]) for r in rows])
    gy = np.array([f32(r["gyro_y"]) for r in rows])
    zeros = np.zeros(len(rows), f32)
    setpoint = np.stack(
        [[f32(r["roll_rate_sp"]) for r in rows], [f32(r["pitch_rate_sp"]) for r in rows], zeros], 1
    )
    measured = np.stack([gx, -gy, zeros], 1)  # pitch is measured as -gyro.y, as the rate PID does
    return setpoint, measured


@pytest.mark.parametrize("name", ["golden_snn_flown_log07.csv", "golden_pid_flown_log03.csv"])
def test_core_reproduces_golden_outputs(deck_host, authors_blob_path, shared_data, tmp_path, name):
    rows = golden_rows(shared_data, name)
    setpoint, measured = golden_inputs(rows)
    lines = f32_lines(np.zeros(len(rows)), setpoint, measured)
    out = run_replay(deck_host / "deck_replay", authors_blob_path, lines, tmp_path)
    got = np.array([[np.float32(v) for v in fields[:6]] for fields in out], np.float32)
    want = np.array([[np.float32(r[k]) for k in TERMS] for r in rows], np.float32)
    assert got.shape == want.shape == (len(rows), 6)
    assert len(rows) > 13000
    # Compared as numbers: step 0's outputs are -0 in the file (GOLDEN.md §8), equal to any zero.
    mismatches = np.argwhere(got != want)
    assert mismatches.size == 0, f"{len(mismatches)} mismatches, first at (step, column) {mismatches[0]}"
    # Yaw does not run in the authors' network (axis mask 0b011): its terms are exactly zero.
    assert all(float(v) == 0.0 for fields in out for v in fields[6:9])


def test_core_reproduces_golden_internals(deck_host, authors_blob_path, shared_data, tmp_path):
    rows = golden_rows(shared_data, "golden_snn_flown_log07.csv")[:200]
    internal = golden_rows(shared_data, "golden_snn_flown_log07_roll_internal_first200.csv")
    setpoint, measured = golden_inputs(rows)
    out = run_replay(
        deck_host / "deck_replay", authors_blob_path, f32_lines(np.zeros(200), setpoint, measured), tmp_path,
        "--internal", "0",
    )  # fmt: skip
    assert len(out) == len(internal) == 200
    for step, (fields, want) in enumerate(zip(out, internal, strict=True)):
        extra = fields[18:]  # per pathway P, I, D: enc, hid, y
        for k, term in enumerate("pid"):
            assert extra[3 * k] == want[f"enc_{term}"], f"step {step} enc_{term}"
            assert extra[3 * k + 1] == want[f"hid_{term}"], f"step {step} hid_{term}"
            assert np.float32(extra[3 * k + 2]) == np.float32(want[f"li_{term}"]), f"step {step} li_{term}"
        assert [int(c) for c in fields[9:12]] == [want[f"hid_{t}"].count("1") for t in "pid"]
