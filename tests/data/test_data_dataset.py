"""The dataset format: writing, reading, gaps, damage, kill -9 survival, repair, training grade."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from tests_data_helpers import CHANNELS, ROW_BYTES, make_fields, rows

from neurocf_common.errors import UserFacingError
from training.data.chunks import HEADER_SIZE
from training.data.dataset import CHUNK_FILE, DatasetWriter, open_dataset, repair_dataset
from training.data.flight import flight_from_dataset, require_training_grade


def _write(path, n_appends=10, rows_per_append=25, **writer_kwargs):
    with DatasetWriter(path, make_fields(), **writer_kwargs) as writer:
        for k in range(n_appends):
            writer.append(rows(k * rows_per_append, rows_per_append))
    return writer


def test_round_trip_and_completed_manifest(tmp_path):
    path = tmp_path / "rec"
    _write(path, flush_samples=100)
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["complete"] and manifest["n_samples"] == 250 and manifest["n_chunks"] == 3
    assert len(manifest["files"][CHUNK_FILE]["sha256"]) == 64
    assert [c["name"] for c in manifest["channels"]] == [c[0] for c in CHANNELS]
    dataset = open_dataset(path)
    columns = dataset.columns()
    expected = rows(0, 250)
    for name, values in expected.items():
        assert columns[name].dtype == np.dtype(values.dtype).newbyteorder("<")
        assert np.array_equal(columns[name], values)
    assert dataset.rate_hz == 500.0 and dataset.synchronous and dataset.source_kind == "appchannel"


def test_manifest_is_written_at_the_start(tmp_path):
    path = tmp_path / "rec"
    writer = DatasetWriter(path, make_fields(notes="bench test"))
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["complete"] is False and manifest["notes"] == "bench test"
    assert manifest["source"]["kind"] == "appchannel" and manifest["start_time"].endswith("Z")
    writer.close()


def test_a_chunk_at_least_every_flush_interval(tmp_path):
    now = [0.0]
    path = tmp_path / "rec"
    writer = DatasetWriter(path, make_fields(), flush_interval_s=0.5, clock=lambda: now[0])
    writer.append(rows(0, 3))
    assert writer.n_chunks == 0  # 3 rows, no time passed: buffered
    now[0] = 0.49
    writer.append(rows(3, 3))
    assert writer.n_chunks == 0
    now[0] = 0.5
    writer.append(rows(6, 1))
    assert writer.n_chunks == 1 and (path / CHUNK_FILE).stat().st_size > HEADER_SIZE
    writer.append(rows(7, 1))
    now[0] = 1.1
    writer.poll()  # the recorder's idle loop flushes without new rows
    assert writer.n_chunks == 2
    writer.close()
    assert open_dataset(path).n_samples == 8


def test_gaps_are_recorded_not_bridged(tmp_path):
    path = tmp_path / "rec"
    with DatasetWriter(path, make_fields()) as writer:
        writer.append(rows(0, 10))
        gap = writer.mark_gap(
            "app-channel sequence jump", missing_samples=4, t_from_us=18_000, t_to_us=28_000
        )
        writer.append(rows(14, 10))
    assert gap.before_sample == 10
    dataset = open_dataset(path)
    assert dataset.n_samples == 20 and len(dataset.gaps) == 1
    assert dataset.gaps[0].reason == "app-channel sequence jump" and dataset.gaps[0].missing_samples == 4
    assert flight_from_dataset(dataset).gap_before == (10,)


def test_bad_chunk_crc_is_refused_unless_recovering(tmp_path):
    path = tmp_path / "rec"
    _write(path, flush_samples=50)
    data = bytearray((path / CHUNK_FILE).read_bytes())
    chunk = HEADER_SIZE + 50 * ROW_BYTES
    data[2 * chunk + HEADER_SIZE + 5] ^= 0xFF  # inside chunk 2's payload
    (path / CHUNK_FILE).write_bytes(bytes(data))
    with pytest.raises(UserFacingError, match=r"samples\.chunks: chunk 2 at byte \d+: payload CRC mismatch"):
        open_dataset(path)
    recovered = open_dataset(path, recover=True)
    assert recovered.n_samples == 100 and recovered.problems
    assert np.array_equal(recovered.columns()["timestamp_us"], rows(0, 100)["timestamp_us"])


def test_unclosed_recording_is_refused_then_repaired(tmp_path):
    path = tmp_path / "rec"
    writer = DatasetWriter(path, make_fields(), flush_samples=20, clock=lambda: 0.0)
    writer.append(rows(0, 60))  # three chunks written
    writer.append(rows(60, 10))  # 10 rows pending: lost with the process, as a kill -9 would
    with pytest.raises(UserFacingError, match="not closed.*dataset repair"):
        open_dataset(path)
    with (path / CHUNK_FILE).open("ab") as handle:  # a half-written fourth chunk
        handle.write(b"NCDK\x03\x00\x00\x00" + b"\x01" * 30)
    report = repair_dataset(path)
    assert report.chunks_kept == 3 and report.samples_kept == 60 and report.dropped_bytes == 38
    assert report.dropped_file.read_bytes().startswith(b"NCDK")  # the tail is kept aside, not deleted
    dataset = open_dataset(path)
    assert dataset.n_samples == 60 and dataset.manifest["repaired"]["dropped_bytes"] == 38
    assert repair_dataset(path).changed is False


def test_manifest_errors_name_the_problem(tmp_path):
    with pytest.raises(UserFacingError, match="source_kind"):
        DatasetWriter(tmp_path / "a", make_fields(source_kind="radio"))
    with pytest.raises(UserFacingError, match="unknown manifest fields"):
        DatasetWriter(tmp_path / "b", {**make_fields(), "rate": 5})
    fields = make_fields()
    fields["channels"] = [c for c in fields["channels"] if c[0] != "timestamp_us"]
    with pytest.raises(UserFacingError, match="timestamp_us"):
        DatasetWriter(tmp_path / "c", fields)
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "keep.txt").write_text("x")
    with pytest.raises(UserFacingError, match="not overwriting"):
        DatasetWriter(tmp_path / "d", make_fields())
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "manifest.json").write_text("{not json")
    with pytest.raises(UserFacingError, match=r"manifest\.json: not valid JSON"):
        open_dataset(tmp_path / "e")
    (tmp_path / "e" / "manifest.json").write_text(
        '{"format": "neuro-crazyflie-dataset", "format_version": 1}'
    )
    with pytest.raises(UserFacingError, match="damaged manifest"):
        open_dataset(tmp_path / "e")


def test_append_refuses_unsafe_casts_and_missing_channels(tmp_path):
    with DatasetWriter(tmp_path / "rec", make_fields()) as writer:
        bad = rows(0, 5)
        bad["timestamp_us"] = bad["timestamp_us"].astype(np.float64)
        with pytest.raises(ValueError, match="timestamp_us"):
            writer.append(bad)
        partial = rows(0, 5)
        del partial["gyro.x"]
        with pytest.raises(ValueError, match="missing \\['gyro.x'\\]"):
            writer.append(partial)


def test_training_grade_refuses_100_hz_log_blocks(tmp_path):
    path = tmp_path / "cflib"
    fields = make_fields(source_kind="logblocks", rate_hz=100.0, synchronous=False)
    with DatasetWriter(path, fields) as writer:
        writer.append(rows(0, 200, period_us=10_000))
    flight = flight_from_dataset(open_dataset(path))
    with pytest.raises(UserFacingError) as caught:
        require_training_grade(flight)
    message = str(caught.value)
    assert "100.0 Hz" in message and "2 ms" in message
    assert "µSD" in message and "app-channel" in message and "log blocks top out at 100 Hz" in message


def test_training_grade_refuses_asynchronous_and_accepts_500_hz(tmp_path):
    with DatasetWriter(tmp_path / "a", make_fields(synchronous=False)) as writer:
        writer.append(rows(0, 50))
    with pytest.raises(UserFacingError, match="not synchronous"):
        require_training_grade(open_dataset(tmp_path / "a"))
    with DatasetWriter(tmp_path / "b", make_fields()) as writer:
        writer.append(rows(0, 50))
    require_training_grade(open_dataset(tmp_path / "b"))
    with DatasetWriter(tmp_path / "c", make_fields()) as writer:  # claims 500 Hz, stamps say 250 Hz
        writer.append(rows(0, 50, period_us=4000))
    with pytest.raises(UserFacingError, match="measured rate 250.0 Hz"):
        require_training_grade(open_dataset(tmp_path / "c"))


# --------------------------------------------------------------------------------------------- kill -9

_CHILD = textwrap.dedent(
    """
    import sys, time
    sys.path[:0] = {paths!r}
    from tests_data_helpers import make_fields, rows
    from training.data.chunks import encode_samples
    from training.data.dataset import DatasetWriter
    writer = DatasetWriter({target!r}, make_fields(), flush_samples=40)
    start = 0
    while True:
        writer.append(rows(start, 40))
        start += 40
        if writer.n_chunks == {n_chunks}:
            if {partial!r}:
                blob = encode_samples(writer.n_chunks, list(rows(start, 40).values()))
                writer._file.write(blob[: len(blob) // 2])
                writer._file.flush()
            print("ready", flush=True)
            if {partial!r}:
                time.sleep(60)
        time.sleep(0.001)
    """
)


def _kill_writer(tmp_path, n_chunks: int, partial: bool):
    target = tmp_path / "rec"
    here = os.path.dirname(__file__)
    repo = os.path.dirname(os.path.dirname(here))
    code = _CHILD.format(paths=[here, repo], target=str(target), n_chunks=n_chunks, partial=partial)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    return target


def test_kill_9_mid_chunk_loses_only_the_partial_chunk(tmp_path):
    target = _kill_writer(tmp_path, n_chunks=12, partial=True)
    with pytest.raises(UserFacingError):
        open_dataset(target)
    report = repair_dataset(target)
    assert report.chunks_kept == 12 and report.samples_kept == 480 and report.dropped_bytes > 0
    dataset = open_dataset(target)
    assert np.array_equal(dataset.columns()["timestamp_us"], rows(0, 480)["timestamp_us"])
    assert np.array_equal(dataset.columns()["gyro.x"], rows(0, 480)["gyro.x"])


def test_kill_9_at_an_arbitrary_instant(tmp_path):
    target = _kill_writer(tmp_path, n_chunks=25, partial=False)
    repair_dataset(target)
    dataset = open_dataset(target)
    n = dataset.n_samples
    assert n >= 25 * 40 and n % 40 == 0
    assert np.array_equal(dataset.columns()["timestamp_us"], rows(0, n)["timestamp_us"])
