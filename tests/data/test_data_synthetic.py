"""Synthetic flights: deterministic, realistic amplitudes, PID targets from the reference PID."""

from __future__ import annotations

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.data.dataset import open_dataset
from training.data.flight import flight_from_dataset, require_training_grade
from training.data.synthetic import KINDS, synthetic_flight, write_synthetic_dataset
from training.pid import rate_pid_terms

FIELDS = ("setpoint", "gyro", "pid_p", "pid_i", "pid_d")


def test_same_seed_same_flight_other_seed_other_flight():
    a, b, c = synthetic_flight(7, 6.0), synthetic_flight(7, 6.0), synthetic_flight(8, 6.0)
    for field in FIELDS:
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert not np.array_equal(a.setpoint, c.setpoint)


@pytest.mark.parametrize("kind", KINDS)
def test_amplitudes_like_real_flights(kind):
    flight = synthetic_flight(1, 10.0, kind)
    assert flight.rate_hz == 500.0 and flight.synchronous and flight.n_samples == 5000
    assert np.abs(flight.setpoint[:, :2]).max() <= 60.0 and np.abs(flight.setpoint[:, 2]).max() <= 30.0
    airborne = slice(500, None)
    measured = np.stack([flight.gyro[:, 0], -flight.gyro[:, 1], flight.gyro[:, 2]], axis=1)
    error_rms = np.sqrt(np.mean((flight.setpoint - measured)[airborne] ** 2, axis=0))
    assert np.all(error_rms[:2] > 2.0) and np.all(error_rms[:2] < 30.0)
    assert np.abs(np.diff(flight.setpoint[airborne], axis=0)).max() < 5.0  # no setpoint jumps
    assert np.all(flight.setpoint[:500] == 0)  # on the ground first
    assert np.isnan(flight.snn_p).all()
    require_training_grade(flight)


def test_targets_are_the_reference_pid_of_the_float32_inputs():
    flight = synthetic_flight(2, 4.0)
    ground = np.zeros(flight.n_samples, dtype=bool)
    ground[:500] = True
    terms = rate_pid_terms(flight.setpoint, flight.gyro, reset_mask=ground)
    assert np.array_equal(terms["i"].astype(np.float64), flight.pid_i)
    assert np.array_equal(terms["d"].astype(np.float64), flight.pid_d)
    assert flight.raw["gyro.x"].dtype == np.float32


def test_written_datasets_read_back(tmp_path):
    paths = write_synthetic_dataset(tmp_path / "synth", seed=3, n_flights=2, duration_s=4.0)
    assert [p.name for p in paths] == ["flight_000", "flight_001"]
    flights = [flight_from_dataset(open_dataset(p)) for p in paths]
    assert flights[0].n_samples == 2000 and not np.array_equal(flights[0].setpoint, flights[1].setpoint)
    again = synthetic_flight([3, 1], 4.0)
    assert np.array_equal(again.pid_p, flights[1].pid_p)
    manifest = open_dataset(paths[0]).manifest
    assert manifest["source"]["kind"] == "synthetic" and manifest["n_chunks"] == 8  # 0.5 s chunks
    assert "seed=3-0" in manifest["notes"]


def test_bad_arguments():
    with pytest.raises(ValueError, match="kind"):
        synthetic_flight(1, 5.0, "sine")
    with pytest.raises(UserFacingError, match="duration"):
        synthetic_flight(1, 0.5)
