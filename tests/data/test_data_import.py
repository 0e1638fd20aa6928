"""µSD import is lossless, and load_flight reads a log and its dataset identically."""

from __future__ import annotations

import hashlib
import warnings

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.data.dataset import open_dataset
from training.data.flight import load_flight, require_training_grade
from training.data.importer import import_usdlog
from training.data.usdlog import fixed_frequency_event, read_usdlog, write_usdlog


@pytest.mark.shared_data
def test_import_of_a_real_log_is_bit_exact(shared_data, tmp_path):
    source = shared_data / "crazyflie-suite/pid_flown/log00"
    dataset = import_usdlog(source, tmp_path / "ds")
    log = read_usdlog(source)
    event = log.event()
    columns = open_dataset(tmp_path / "ds").columns()
    assert list(columns) == list(event)
    assert np.array_equal(columns["timestamp_us"], event["timestamp_us"])
    for name in list(event)[1:]:
        assert columns[name].dtype == np.float32
        assert np.array_equal(columns[name].view(np.uint32), event[name].view(np.uint32)), name
    (source_file,) = dataset.manifest["source"]["files"]
    assert source_file["sha256"] == hashlib.sha256(source.read_bytes()).hexdigest()
    assert source_file["usdlog_version"] == 2 and source_file["crc_ok"] is True
    assert dataset.source_kind == "usd" and dataset.synchronous and 505 < dataset.rate_hz < 510
    units = {c.name: c.unit for c in dataset.channels}
    assert (
        units["gyro.x"] == "deg/s" and units["pid_rate.roll_outP"] == "cmd" and units["timestamp_us"] == "us"
    )


@pytest.mark.shared_data
def test_load_flight_same_from_log_and_dataset(shared_data, tmp_path):
    source = shared_data / "crazyflie-suite/snn_flown/log07"
    import_usdlog(source, tmp_path / "ds")
    from_log, from_dataset = load_flight(source), load_flight(tmp_path / "ds")
    assert from_log.name == from_dataset.name == "snn_flown/log07"
    for field in ("t_s", "setpoint", "gyro", "pid_p", "pid_i", "pid_d", "snn_p", "snn_i", "snn_d"):
        assert np.array_equal(getattr(from_log, field), getattr(from_dataset, field)), field
    assert from_log.raw["gyro.y"].dtype == np.float32
    assert np.array_equal(
        from_log.gyro[:, 1], from_log.raw["gyro.y"].astype(np.float64)
    )  # as logged, not negated
    assert np.array_equal(from_log.setpoint[:, 0], from_log.raw["controller.rollRate"])
    assert from_log.t_s[0] == 0.0 and from_log.setpoint.shape == (from_log.n_samples, 3)
    require_training_grade(from_log)
    assert np.all(from_log.snn_p[:3000, :2] == 0)  # held in reset on the ground


def test_flight_without_pid_or_snn_terms_has_nan(tmp_path):
    event = fixed_frequency_event(
        [(n, "f") for n in ("gyro.x", "gyro.y", "gyro.z")]
        + [(f"controller.{a}Rate", "f") for a in ("roll", "pitch", "yaw")]
    )
    columns = {"timestamp_us": np.arange(20, dtype=np.int64) * 2000}
    columns.update({v.name: np.ones(20, np.float32) for v in event.variables})
    write_usdlog(tmp_path / "log", [event], {"fixedFrequency": columns})
    flight = load_flight(tmp_path / "log")
    assert np.isnan(flight.pid_p).all() and np.isnan(flight.snn_d).all() and not flight.has_pid()


def test_flight_needs_setpoints_and_gyro(tmp_path):
    event = fixed_frequency_event([("gyro.x", "f")])
    write_usdlog(
        tmp_path / "log",
        [event],
        {"fixedFrequency": {"timestamp_us": np.arange(5) * 2000, "gyro.x": np.zeros(5, np.float32)}},
    )
    with pytest.raises(UserFacingError, match="lacks the channels"):
        load_flight(tmp_path / "log")


def test_import_refuses_bad_logs_clearly(tmp_path):
    empty = tmp_path / "log01"
    empty.write_bytes(b"")
    with pytest.raises(UserFacingError, match="log01: empty file"):
        import_usdlog(empty, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    with pytest.raises(UserFacingError, match="no such file"):
        load_flight(tmp_path / "missing")


def test_truncated_log_imports_with_its_warning_in_the_notes(tmp_path):
    event = fixed_frequency_event([("gyro.x", "f")])
    write_usdlog(
        tmp_path / "log",
        [event],
        {"fixedFrequency": {"timestamp_us": np.arange(30) * 2000, "gyro.x": np.arange(30, dtype=np.float32)}},
    )
    data = (tmp_path / "log").read_bytes()
    (tmp_path / "log").write_bytes(data[:-9])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dataset = import_usdlog(tmp_path / "log", tmp_path / "ds")
    assert dataset.n_samples == 29 and "truncated" in dataset.manifest["notes"]
