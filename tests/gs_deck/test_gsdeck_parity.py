"""``groundstation deck parity``: the C++ core (deck_replay) against the Python reference on a log's wire
inputs; on synthetic data (always), on a real flight (shared data), and a check that it can fail."""

from __future__ import annotations

import json

import numpy as np
import pytest

from groundstation.cli import main
from groundstation.deck import parity
from training.data.dataset import DatasetWriter


def synthetic_dataset(path, n: int = 1500) -> None:
    """Rates that sweep the encoder's range, as float32 columns of a dataset."""
    t = np.arange(n)
    rng = np.random.default_rng(11)
    cols = {"timestamp_us": (t * 2000).astype(np.int64)}
    for k, name in enumerate(("gyro.x", "gyro.y", "gyro.z")):
        cols[name] = (300 * np.sin(t / (40 + 7 * k)) + rng.normal(0, 20, n)).astype(np.float32)
    for k, name in enumerate(("controller.rollRate", "controller.pitchRate", "controller.yawRate")):
        cols[name] = (250 * np.sign(np.sin(t / (90 + 13 * k)))).astype(np.float32)
    channels = [{"name": "timestamp_us", "dtype": "int64", "unit": "us"}]
    channels += [{"name": c, "dtype": "float32", "unit": "deg/s"} for c in cols if c != "timestamp_us"]
    fields = {"source_kind": "synthetic", "channels": channels, "rate_hz": 500.0, "synchronous": True}
    with DatasetWriter(path, fields) as writer:
        writer.append(cols)


def test_parity_on_synthetic_flight_json(deck_host, tmp_path, capsys):
    synthetic_dataset(tmp_path / "synth")
    code = main(["deck", "parity", "--log", str(tmp_path / "synth"), "--steps", "1200", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    assert (
        result["steps"] == 1200 and result["spike_mismatch_steps"] == 0 and result["max_abs_output_diff"] == 0
    )


def test_parity_reports_differences_when_they_exist(deck_host, default_weights, other_weights):
    """Run the core on another seed's blob: the comparison must see the spikes and terms differ."""
    rng = np.random.default_rng(2)
    inputs = parity.wire_inputs(rng.uniform(-300, 300, (400, 3)), rng.uniform(-300, 300, (400, 3)))
    ref = parity.reference_outputs(default_weights.params, inputs)
    core = parity.core_outputs(other_weights.blob, inputs)
    result = parity.compare(*ref, *core)
    assert result.spike_mismatch_steps > 300 and result.max_abs_output_diff > 0
    assert result.first_mismatch_step is not None and result.first_mismatch_step < 5
    same = parity.compare(*ref, *parity.core_outputs(default_weights.blob, inputs))
    assert same.spike_mismatch_steps == 0 and same.output_mismatch_steps == 0
    assert np.count_nonzero(ref[0]) > 400  # the default network is alive on these inputs


def test_parity_on_a_real_flight(deck_host, shared_data, capsys):
    log = shared_data / "crazyflie-suite" / "snn_flown" / "log07"
    assert main(["deck", "parity", "--log", str(log), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["steps"] == 10_000
    assert result["spike_mismatch_steps"] == 0 and result["max_abs_output_diff"] == 0


def test_parity_refuses_a_log_without_rates(tmp_path, capsys):
    missing = tmp_path / "nothing"
    assert main(["deck", "parity", "--log", str(missing)]) == 2
    assert "error:" in capsys.readouterr().err


@pytest.mark.parametrize("steps", ["0", "-3"])
def test_parity_refuses_bad_step_counts(steps, capsys):
    assert main(["deck", "parity", "--log", "x", "--steps", steps]) == 2
    assert "--steps must be at least 1" in capsys.readouterr().err
