"""Issue #18, findings 8 (ENOSPC, EROFS) and 9: outputs fail fast and atomically, and what was done is kept.

A full disk is simulated by ``full_disk`` (``os.write`` raising ENOSPC after a byte budget: the lowest
layer every writer here uses), and, where the kernel allows it, by a real 64 KiB tmpfs.
"""

from __future__ import annotations

import errno
import json
import subprocess

import numpy as np
import pytest
from input_safety_helpers import full_disk, run_cli, write_small_usdlog

from neurocf_common.atomic import check_output_dir, write_bytes_atomic
from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DEFAULT_MODEL
from training.data.chunks import HEADER_SIZE
from training.data.dataset import CHUNK_FILE, MANIFEST_NAME, DatasetWriter, open_dataset, repair_dataset

TIMEOUT_S = 60.0
CHANNELS = [("timestamp_us", "int64", "us"), ("gyro.x", "float32", "deg/s")]
FIELDS = {"source_kind": "appchannel", "channels": CHANNELS, "rate_hz": 500.0, "synchronous": True}


def _rows(start, n):
    index = np.arange(start, start + n)
    return {"timestamp_us": index.astype(np.int64) * 2000, "gyro.x": index.astype(np.float32)}


def _no_hidden_files(directory):
    return [p.name for p in directory.rglob(".*")]


def test_atomic_write_on_a_full_disk_leaves_the_old_file(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with full_disk(after_bytes=10), pytest.raises(UserFacingError, match="the disk is full"):
        write_bytes_atomic(target, b"n" * 100)
    assert target.read_bytes() == b"old" and _no_hidden_files(tmp_path) == []


def test_export_on_a_full_disk_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "w.snnw"
    with full_disk(after_bytes=100):
        result = run_cli(["export", DEFAULT_MODEL, "--out", out], TIMEOUT_S)
    assert result.code == 2 and "the disk is full" in result.err and not result.traceback_shown
    assert not out.exists() and _no_hidden_files(tmp_path) == []


def test_dataset_writer_on_a_full_disk_keeps_the_whole_chunks_unclosed(tmp_path):
    path = tmp_path / "rec"
    writer = DatasetWriter(path, FIELDS, flush_samples=50, clock=lambda: 0.0)
    writer.append(_rows(0, 150))  # three chunks on disk
    chunk_bytes = HEADER_SIZE + 50 * 12
    with full_disk(after_bytes=chunk_bytes // 2):  # the fourth chunk is cut half way
        with pytest.raises(UserFacingError, match=r"the disk is full.*150 samples.*dataset repair"):
            writer.append(_rows(150, 50))
        with pytest.raises(UserFacingError):
            writer.append(_rows(200, 50))  # the writer stays stopped
        writer.close()  # leaves it unclosed, tries nothing more
    assert (path / CHUNK_FILE).stat().st_size == 3 * chunk_bytes  # no torn chunk left behind
    assert json.loads((path / MANIFEST_NAME).read_text())["complete"] is False
    with pytest.raises(UserFacingError, match="not closed"):
        open_dataset(path)  # never reads as a valid dataset
    report = repair_dataset(path)
    assert report.applied and report.samples_kept == 150 and report.lost_samples == 0
    assert open_dataset(path).n_samples == 150


def test_dataset_writer_claims_its_directory_exclusively(tmp_path):
    first = DatasetWriter(tmp_path / "rec", FIELDS)
    with pytest.raises(UserFacingError, match="not overwriting"):
        DatasetWriter(tmp_path / "rec", FIELDS)
    (tmp_path / "empty").mkdir()
    second = DatasetWriter(tmp_path / "empty", FIELDS)  # an empty directory may be taken
    first.close()
    second.close()
    assert open_dataset(tmp_path / "rec").n_samples == 0
    assert _no_hidden_files(tmp_path) == []  # the manifests' temporary files are gone


def test_import_usd_on_a_full_disk_leaves_no_partial_dataset(tmp_path):
    logs = [write_small_usdlog(tmp_path / f"log{k:02d}", 600) for k in range(2)]
    out = tmp_path / "o"
    with full_disk(after_bytes=30_000):  # the first import (about 23 KB) fits, the second does not
        result = run_cli(["import-usd", "--out", out, *logs], TIMEOUT_S)
    assert result.code == 1 and "the disk is full" in result.err and not result.traceback_shown
    (imported,) = [p for p in out.iterdir()]
    assert open_dataset(imported).n_samples == 600 and _no_hidden_files(out) == []


def test_synth_on_a_full_disk_keeps_the_complete_flights_and_says_where(tmp_path):
    out = tmp_path / "s"
    with full_disk(after_bytes=250_000):  # about two 1.5 s flights (51 KiB each) and part of a third
        result = run_cli(["dataset", "synth", "--out", out, "--flights", "8", "--duration", "1.5"], TIMEOUT_S)
    assert result.code == 2 and not result.traceback_shown
    flights = sorted(p.name for p in out.iterdir())
    assert flights and f"{len(flights)} complete flights are in {out}" in result.err
    for name in flights:
        assert open_dataset(out / name).n_samples == 750
    assert _no_hidden_files(out) == []


def test_synth_refuses_an_output_without_room_before_any_work(tmp_path, monkeypatch):
    import os

    real = os.statvfs

    class Tiny:
        def __init__(self, fs):
            self.f_flag, self.f_frsize, self.f_bavail = fs.f_flag, fs.f_frsize, 1

    monkeypatch.setattr(os, "statvfs", lambda p: Tiny(real(p)))
    result = run_cli(["dataset", "synth", "--out", tmp_path / "s"], TIMEOUT_S)
    assert result.code == 2 and "it needs about" in result.err and not (tmp_path / "s").exists()


def test_read_only_output_fails_fast(tmp_path, monkeypatch):
    import os

    real = os.statvfs

    class ReadOnly:
        def __init__(self, fs):
            self.f_flag, self.f_frsize, self.f_bavail = fs.f_flag | os.ST_RDONLY, fs.f_frsize, fs.f_bavail

    monkeypatch.setattr(os, "statvfs", lambda p: ReadOnly(real(p)))
    with pytest.raises(UserFacingError, match="read-only"):
        check_output_dir(tmp_path / "x")
    log = write_small_usdlog(tmp_path / "log00")
    result = run_cli(["replay", "--model", "pid", "--log", log, "--out", tmp_path / "r.csv"], TIMEOUT_S)
    assert result.code == 2 and "read-only" in result.err


def test_erofs_while_writing_is_one_line(tmp_path):
    with full_disk(after_bytes=0, error=errno.EROFS):
        result = run_cli(["export", DEFAULT_MODEL, "--out", tmp_path / "w.snnw"], TIMEOUT_S)
    assert result.code == 2 and "read-only" in result.err and not result.traceback_shown


def test_checkpoint_on_a_full_disk_leaves_no_cut_short_checkpoint(tmp_path):
    from training.config import resolve_config
    from training.data.segments import flight_window
    from training.data.synthetic import synthetic_flight
    from training.train import TrainingData, build_model, save_model, train
    from training.windows import flight_series

    config = resolve_config("quick", None, {"epochs": 1, "batches_per_epoch": 1, "axes": "roll"})
    model = build_model(config)
    flights = [synthetic_flight([5, k], 10.0) for k in range(2)]
    data = TrainingData([flight_series(f, model.axes, flight_window(f)) for f in flights])
    data.files = [{"file": f.name, "name": f.name, "sha256": "0"} for f in flights]
    result = train(data, config, initial=model)
    out = tmp_path / "m"
    save_model(out, result, config, data)
    old_checkpoint = (out / "checkpoint.pt").read_bytes()
    assert len(old_checkpoint) > 1000
    model_bytes = len((out / "model.json").read_bytes()) + len((out / "weights.snnw").read_bytes())
    with full_disk(after_bytes=model_bytes + 4096), pytest.raises(UserFacingError) as caught:
        save_model(out, result, config, data, overwrite=True)
    assert "the disk is full" in str(caught.value) and "model itself is complete" in str(caught.value)
    assert not (out / "checkpoint.pt").exists()  # neither cut short nor the old model's
    assert run_cli(["export", out, "--out", tmp_path / "again.snnw"], TIMEOUT_S).code == 0
    assert _no_hidden_files(out) == []


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A real 64 KiB tmpfs (root only); skipped where mounting is not permitted."""
    mount = tmp_path / "tiny"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", str(mount)], check=False)


def test_synth_on_a_real_full_tmpfs(tiny_tmpfs):
    result = run_cli(["dataset", "synth", "--out", tiny_tmpfs / "s", "--flights", "3", "--duration", "1.5"])
    # 51 KiB a flight: the space check refuses three at once before any work
    assert result.code == 2 and "it needs about" in result.err
    result = run_cli(["dataset", "synth", "--out", tiny_tmpfs / "t", "--flights", "1", "--duration", "1.5"])
    assert result.code == 0, result.err
    for attempt in ("u", "v"):  # now really full: ENOSPC while writing, never a partial flight
        result = run_cli(
            ["dataset", "synth", "--out", tiny_tmpfs / attempt, "--flights", "1", "--duration", "1.2"]
        )
        assert result.code == 2 and not result.traceback_shown
        if (tiny_tmpfs / attempt).exists():
            for flight in (tiny_tmpfs / attempt).iterdir():
                open_dataset(flight)
    assert _no_hidden_files(tiny_tmpfs) == []
