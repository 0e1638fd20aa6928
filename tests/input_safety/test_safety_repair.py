"""Issue #18, finding 3: ``dataset repair`` never hides a loss; ``info`` and ``verify`` flag one."""

from __future__ import annotations

import json
import shutil

import pytest
from input_safety_helpers import run_cli

from training.data.chunks import HEADER_SIZE
from training.data.dataset import CHUNK_FILE, MANIFEST_NAME, open_dataset, repair_dataset
from training.data.synthetic import ROW_BYTES

RATE = 500.0
CHUNK_ROWS = 250  # 0.5 s at 500 Hz
CHUNK_BYTES = HEADER_SIZE + CHUNK_ROWS * ROW_BYTES


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    out = tmp_path_factory.mktemp("repair_base") / "s"
    result = run_cli(["dataset", "synth", "--out", out, "--flights", "1", "--duration", "10"])
    assert result.code == 0, result.err
    return out / "flight_000"


@pytest.fixture
def dataset(synthetic, tmp_path):
    """A closed synthetic flight of 10 s: 5000 samples in 20 chunks (a fresh copy per test)."""
    path = tmp_path / "flight_000"
    shutil.copytree(synthetic, path)
    assert open_dataset(path).n_samples == 5000
    return path


def _cut(path, keep_bytes):
    chunks = path / CHUNK_FILE
    chunks.write_bytes(chunks.read_bytes()[:keep_bytes])


@pytest.mark.parametrize(
    ("damage", "kept", "lost_chunks"),
    [("cut at a chunk boundary", 1 * CHUNK_ROWS, 19), ("emptied", 0, 20), ("deleted", 0, 20)],
)
def test_repair_states_the_loss_and_refuses_without_accept_loss(dataset, damage, kept, lost_chunks):
    if damage == "deleted":
        (dataset / CHUNK_FILE).unlink()
    else:
        _cut(dataset, CHUNK_BYTES if kept else 0)
    before = {p.name: p.read_bytes() for p in dataset.iterdir()}
    result = run_cli(["dataset", "repair", dataset])
    assert result.code == 1
    lost = 5000 - kept
    assert f"{lost} samples ({lost / RATE:.2f} s) in {lost_chunks} chunks" in result.err
    assert "--accept-loss" in result.err and "nothing to repair" not in result.out + result.err
    assert len(result.err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in dataset.iterdir()} == before  # nothing touched
    assert run_cli(["dataset", "info", dataset]).code == 2  # still refused, not a valid smaller dataset


def test_accepted_loss_keeps_the_original_manifest_and_is_flagged_forever(dataset):
    original = (dataset / MANIFEST_NAME).read_bytes()
    _cut(dataset, 3 * CHUNK_BYTES)
    result = run_cli(["dataset", "repair", dataset, "--accept-loss"])
    assert result.code == 0, result.err
    assert "LOST 4250 samples (8.50 s) in 17 chunks" in result.out
    kept = dataset / f"{MANIFEST_NAME}.orig-0"
    assert kept.read_bytes() == original
    manifest = json.loads((dataset / MANIFEST_NAME).read_text())
    assert manifest["format_version"] == 2 and manifest["n_samples"] == 750
    assert manifest["repaired"]["lost"]["samples"] == 4250 and manifest["repaired"]["accepted_loss"] is True
    info = run_cli(["dataset", "info", dataset])
    assert info.code == 0 and "LOSS" in info.out and "4250 samples (8.50 s)" in info.out
    verify = run_cli(["dataset", "verify", dataset])
    assert verify.code == 1 and "4250 samples" in verify.err
    again = run_cli(["dataset", "repair", dataset])  # nothing more to do, but the loss is still said
    assert again.code == 0 and "4250 samples" in again.out


def test_verify_passes_an_intact_dataset_and_flags_changed_content(dataset):
    good = run_cli(["dataset", "verify", dataset])
    assert good.code == 0 and "verified" in good.out and "5000 samples (10.00 s)" in good.out
    _cut(dataset, 2 * CHUNK_BYTES)
    bad = run_cli(["dataset", "verify", dataset, "--json"])
    assert bad.code == 1
    (entry,) = json.loads(bad.out)
    assert entry["verified"] is False and "differs from the manifest" in entry["problems"][0]


def test_torn_last_chunk_of_an_interrupted_recording_repairs_without_acceptance(dataset):
    manifest = json.loads((dataset / MANIFEST_NAME).read_text())
    manifest["complete"] = False  # as the writer left it before close
    (dataset / MANIFEST_NAME).write_text(json.dumps(manifest))
    _cut(dataset, 4 * CHUNK_BYTES + CHUNK_BYTES // 2)  # killed while writing chunk 4
    report = repair_dataset(dataset)
    assert report.applied and not report.needs_acceptance and report.lost_samples == 0
    assert report.torn_samples == CHUNK_ROWS and report.samples_kept == 4 * CHUNK_ROWS
    assert open_dataset(dataset).n_samples == 1000


def test_damage_inside_an_interrupted_recording_counts_the_intact_chunks_after_it(dataset):
    manifest = json.loads((dataset / MANIFEST_NAME).read_text())
    manifest["complete"] = False
    (dataset / MANIFEST_NAME).write_text(json.dumps(manifest))
    data = bytearray((dataset / CHUNK_FILE).read_bytes())
    data[5 * CHUNK_BYTES + HEADER_SIZE + 10] ^= 0xFF  # chunk 5's payload: its CRC fails
    (dataset / CHUNK_FILE).write_bytes(bytes(data))
    refused = repair_dataset(dataset)
    assert not refused.applied and refused.needs_acceptance
    assert (refused.lost_chunks, refused.lost_samples) == (14, 14 * CHUNK_ROWS)  # chunks 6..19 intact
    result = run_cli(["dataset", "repair", dataset])
    assert result.code == 1 and "3500 samples (7.00 s) in 14 chunks" in result.err
