"""usdlog: round trips, every corruption case, and facts of the authors' real logs."""

from __future__ import annotations

import struct
import warnings
import zlib

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.data.usdlog import (
    FIXED_FREQUENCY_ID,
    UsdEventType,
    UsdLogWarning,
    UsdVariable,
    decode_usdlog,
    encode_header,
    fixed_frequency_event,
    read_usdlog,
    write_usdlog,
)

EVENT = fixed_frequency_event([("gyro.x", "f"), ("gyro.y", "f"), ("motor.m1", "H"), ("radio.rssi", "B")])


def _columns(n: int = 50, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "timestamp_us": 1_000_000 + np.cumsum(rng.integers(1900, 2100, n)).astype(np.int64),
        "gyro.x": rng.normal(0, 50, n).astype(np.float32),
        "gyro.y": rng.normal(0, 50, n).astype(np.float32),
        "motor.m1": rng.integers(0, 65535, n).astype(np.uint16),
        "radio.rssi": rng.integers(0, 255, n).astype(np.uint8),
    }


@pytest.fixture
def log_file(tmp_path):
    path = tmp_path / "log00"
    write_usdlog(path, [EVENT], {"fixedFrequency": _columns()})
    return path


def _quiet_read(path, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_usdlog(path, **kwargs)
    return log, [str(w.message) for w in caught if issubclass(w.category, UsdLogWarning)]


def test_round_trip_arrays_and_bytes(log_file, tmp_path):
    columns = _columns()
    log, notes = _quiet_read(log_file)
    assert log.version == 2 and log.crc_ok and notes == []
    event = log.event()
    assert list(event) == list(columns)
    for name, values in columns.items():
        assert event[name].dtype == values.dtype or name == "timestamp_us"
        assert np.array_equal(event[name], values)
    again = tmp_path / "again"
    write_usdlog(again, log.event_types, log.events)
    assert again.read_bytes() == log_file.read_bytes()


def test_layout_is_the_firmware_layout(log_file):
    data = log_file.read_bytes()
    assert data[0] == 0xBC and struct.unpack_from("<HH", data, 1) == (2, 1)
    assert struct.unpack_from("<H", data, 5)[0] == FIXED_FREQUENCY_ID
    assert data[7:22] == b"fixedFrequency\0"
    assert b"gyro.x(f)\0gyro.y(f)\0motor.m1(H)\0radio.rssi(B)\0" in data
    header = len(encode_header([EVENT]))
    record = 2 + 8 + 4 + 4 + 2 + 1
    assert len(data) == header + 50 * record + 4
    assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])
    event_id, stamp = struct.unpack_from("<HQ", data, header)
    assert event_id == 0xFFFF and stamp == _columns()["timestamp_us"][0]


def test_version_1_stores_milliseconds(tmp_path):
    columns = _columns()
    columns["timestamp_us"] = (columns["timestamp_us"] // 1000) * 1000
    path = tmp_path / "v1"
    write_usdlog(path, [EVENT], {"fixedFrequency": columns}, version=1)
    data = path.read_bytes()
    header = len(encode_header([EVENT], 1))
    assert struct.unpack_from("<HI", data, header)[1] == columns["timestamp_us"][0] // 1000
    log, _ = _quiet_read(path)
    assert log.version == 1 and np.array_equal(log.event()["timestamp_us"], columns["timestamp_us"])
    with pytest.raises(ValueError, match="whole milliseconds"):
        write_usdlog(tmp_path / "bad", [EVENT], {"fixedFrequency": _columns()}, version=1)


def test_mixed_event_types_keep_file_order(tmp_path):
    other = UsdEventType(7, "estTDOA", (UsdVariable("tdoa.idA", "B"), UsdVariable("tdoa.dist", "e")))
    records = [
        (FIXED_FREQUENCY_ID, 1000, [1.0, 2.0, 3, 4]),
        (7, 1500, [9, 0.5]),
        (FIXED_FREQUENCY_ID, 3000, [5.0, 6.0, 7, 8]),
        (7, 3100, [10, 1.5]),
        (7, 3200, [11, -2.0]),
    ]
    path = tmp_path / "mixed"
    write_usdlog(path, [EVENT, other], records)
    log, notes = _quiet_read(path)
    assert notes == [] and log.crc_ok
    assert log.events["estTDOA"]["tdoa.idA"].tolist() == [9, 10, 11]
    assert log.events["estTDOA"]["tdoa.dist"].tolist() == [0.5, 1.5, -2.0]
    assert log.event()["timestamp_us"].tolist() == [1000, 3000]
    again = tmp_path / "again"
    write_usdlog(again, log.event_types, log.events)  # merged back in timestamp order
    assert again.read_bytes() == path.read_bytes()


def test_empty_file_is_named_and_explained(tmp_path):
    path = tmp_path / "log09"
    path.write_bytes(b"")
    with pytest.raises(UserFacingError, match=r"log09: empty file \(0 bytes\)"):
        read_usdlog(path)


def test_bad_magic(tmp_path):
    path = tmp_path / "x"
    path.write_bytes(b"\x00\x02\x00" + b"\0" * 20)
    with pytest.raises(UserFacingError, match="not a Crazyflie usdlog"):
        read_usdlog(path)


def test_unknown_version(log_file):
    data = bytearray(log_file.read_bytes())
    data[1:3] = struct.pack("<H", 7)
    log_file.write_bytes(bytes(data))
    with pytest.raises(UserFacingError, match="unknown usdlog version 7"):
        read_usdlog(log_file)


@pytest.mark.parametrize("cut", [2, 5, 6, 12, 22, 30])
def test_truncated_header(log_file, cut):
    log_file.write_bytes(log_file.read_bytes()[:cut])
    with pytest.raises(UserFacingError, match="truncated header"):
        read_usdlog(log_file)


def test_truncated_last_record_keeps_whole_records(log_file):
    data = log_file.read_bytes()
    log_file.write_bytes(data[: len(data) - 4 - 7])  # no CRC, last record missing its last 7 bytes
    log, notes = _quiet_read(log_file)
    assert len(log.event()["timestamp_us"]) == 49 and not log.crc_ok
    assert len(notes) == 1 and "truncated" in notes[0] and "kept 49 whole records" in notes[0]
    assert "log00" in notes[0]
    assert np.array_equal(log.event()["gyro.x"], _columns()["gyro.x"][:49])


def test_missing_trailer_at_a_record_boundary(log_file):
    data = log_file.read_bytes()
    log_file.write_bytes(data[:-4])
    log, notes = _quiet_read(log_file)
    assert len(log.event()["timestamp_us"]) == 50
    assert "no CRC trailer" in notes[0]


def test_crc_flip_is_an_error_unless_not_strict(log_file):
    data = bytearray(log_file.read_bytes())
    data[-30] ^= 0x01
    log_file.write_bytes(bytes(data))
    with pytest.raises(UserFacingError, match="CRC32 mismatch"):
        read_usdlog(log_file)
    log, notes = _quiet_read(log_file, strict=False)
    assert not log.crc_ok and "CRC32 mismatch" in notes[0] and len(log.event()["timestamp_us"]) == 50


def test_unknown_event_id(log_file):
    data = bytearray(log_file.read_bytes())
    header = len(encode_header([EVENT]))
    record = 21
    struct.pack_into("<H", data, header + 10 * record, 0x1234)
    body = bytes(data[:-4])
    log_file.write_bytes(body + struct.pack("<I", zlib.crc32(body)))
    with pytest.raises(UserFacingError, match="unknown event id 0x1234"):
        read_usdlog(log_file)
    log, notes = _quiet_read(log_file, strict=False)
    assert len(log.event()["timestamp_us"]) == 10 and "0x1234" in notes[0]


def test_decode_from_memory_names_the_source():
    with pytest.raises(UserFacingError, match="<memory>"):
        decode_usdlog(b"")


# ------------------------------------------------------------------------------------------- real logs


def _real_logs(shared_data):
    root = shared_data / "crazyflie-suite"
    return sorted(p for p in root.glob("*_flown/log*") if p.stat().st_size > 0)


@pytest.mark.shared_data
def test_real_logs_facts(shared_data):
    logs = _real_logs(shared_data)
    assert len(logs) == 13
    with_startup_gaps = 0
    for path in logs:
        log, notes = _quiet_read(path)
        assert notes == [] and log.crc_ok and log.version == 2
        (event,) = log.event_types
        assert event.event_id == 0xFFFF and event.name == "fixedFrequency"
        assert len(event.variables) == 24 and {v.type_code for v in event.variables} == {"f"}
        stamps = log.event()["timestamp_us"]
        dt = np.diff(stamps)
        assert 1965 <= np.median(dt) <= 1980
        startup = dt[:100][dt[:100] > 50_000]  # the start-up stalls of the card (not in every log)
        assert np.all((startup > 70_000) & (startup < 470_000))
        with_startup_gaps += len(startup) >= 2
    assert with_startup_gaps == 10  # snn_flown log05, log06 and log07 start cleanly
    names = [v.name for v in event.variables]
    assert names[:6] == [
        "gyro.x",
        "gyro.y",
        "gyro.z",
        "controller.rollRate",
        "controller.pitchRate",
        "controller.yawRate",
    ]
    assert "pid_rate.roll_outP" in names and "snn_pid.pitchrate_i" in names
    short, _ = _quiet_read(shared_data / "crazyflie-suite/snn_flown/log02")
    assert len(short.event()["timestamp_us"]) < 6000


@pytest.mark.shared_data
def test_real_empty_logs_are_refused(shared_data):
    for name in ("pid_flown/log09", "snn_flown/log01"):
        with pytest.raises(UserFacingError, match="empty file"):
            read_usdlog(shared_data / "crazyflie-suite" / name)


@pytest.mark.shared_data
def test_real_log_rewrites_to_identical_bytes(shared_data, tmp_path):
    source = shared_data / "crazyflie-suite/pid_flown/log00"
    log, _ = _quiet_read(source)
    out = tmp_path / "copy"
    write_usdlog(out, log.event_types, log.events)
    assert out.read_bytes() == source.read_bytes()
