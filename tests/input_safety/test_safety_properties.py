"""Property-based tests (hypothesis) of the dataset reader, repair and manifest.

One derandomised profile with fixed example counts (``PROFILE``): the same examples run on every machine
and in CI, so a failure reproduces and the run time is fixed.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from neurocf_common.errors import UserFacingError
from training.data.dataset import (
    CHUNK_FILE,
    DTYPES,
    MANIFEST_NAME,
    DatasetWriter,
    check_manifest,
    open_dataset,
    repair_dataset,
)


def profile(examples: int):
    return settings(
        derandomize=True,
        max_examples=examples,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )


# a recording: extra channels of any dtype, chunks of rows and gap markers in any order
channel_specs = st.lists(st.sampled_from(sorted(DTYPES)), min_size=0, max_size=4)
events = st.lists(st.one_of(st.integers(min_value=1, max_value=40), st.just("gap")), min_size=0, max_size=8)


def _record(path: Path, dtypes: list[str], plan: list, flush: int) -> tuple[dict, int, int]:
    channels = [("timestamp_us", "int64", "us")] + [(f"c{k}", d, "") for k, d in enumerate(dtypes)]
    fields = {"source_kind": "synthetic", "channels": channels, "rate_hz": 500.0, "synchronous": True}
    columns = {name: [] for name, _, _ in channels}
    n_gaps = row = 0
    with DatasetWriter(path, fields, flush_samples=flush, clock=lambda: 0.0) as writer:
        for step in plan:
            if step == "gap":
                writer.mark_gap("test", 1)
                n_gaps += 1
                continue
            part = {"timestamp_us": np.arange(row, row + step, dtype=np.int64) * 2000}
            for k, dtype in enumerate(dtypes):
                part[f"c{k}"] = (np.arange(row, row + step) % 100).astype(DTYPES[dtype])
            writer.append(part)
            for name in part:
                columns[name].append(part[name])
            row += step
    return columns, row, n_gaps


@profile(40)
@given(dtypes=channel_specs, plan=events, flush=st.integers(min_value=1, max_value=30))
def test_what_is_written_reads_back_bit_for_bit(dtypes, plan, flush):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d"
        columns, rows, n_gaps = _record(path, dtypes, plan, flush)
        dataset = open_dataset(path)
        assert dataset.n_samples == rows and len(dataset.gaps) == n_gaps
        for name, parts in columns.items():
            expected = np.concatenate(parts) if parts else np.empty(0)
            assert np.array_equal(dataset.columns()[name], expected.astype(dataset.columns()[name].dtype))
        assert repair_dataset(path).verified  # a verified dataset is left alone


@profile(60)
@given(plan=events, cut=st.floats(min_value=0.0, max_value=1.0), accept=st.booleans())
def test_a_cut_closed_dataset_is_never_repaired_silently(plan, cut, accept):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d"
        _, rows, _ = _record(path, ["float32"], plan, 10)
        chunks = path / CHUNK_FILE
        data = chunks.read_bytes()
        keep = int(len(data) * cut)
        chunks.write_bytes(data[:keep])
        manifest_before = (path / MANIFEST_NAME).read_bytes()
        report = repair_dataset(path, accept_loss=accept)
        if keep == len(data):
            assert report.verified and report.lost_samples == 0
            return
        # anything cut from a closed dataset is a content change: said, and only done when accepted
        assert report.content_changed and report.needs_acceptance
        assert report.samples_kept + report.lost_samples == rows
        assert report.lost_seconds == report.lost_samples / 500.0
        if not accept:
            assert not report.applied and (path / MANIFEST_NAME).read_bytes() == manifest_before
            assert chunks.read_bytes() == data[:keep]
            return
        assert report.applied
        assert (path / f"{MANIFEST_NAME}.orig-0").read_bytes() == manifest_before
        dataset = open_dataset(path)
        assert dataset.n_samples == report.samples_kept
        assert dataset.manifest["repaired"]["lost"]["samples"] == report.lost_samples
        assert dataset.summary()["loss"] is not None  # flagged from now on


@profile(80)
@given(position=st.floats(min_value=0.0, max_value=0.999), bits=st.integers(min_value=0, max_value=7))
def test_any_flipped_bit_is_refused_in_words(position, bits, tmp_path_factory):
    base = tmp_path_factory.getbasetemp() / "flip_base"
    if not base.exists():
        _record(base, ["float32", "int16"], [30, "gap", 30, 30], 10)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d"
        shutil.copytree(base, path)
        data = bytearray((path / CHUNK_FILE).read_bytes())
        data[int(len(data) * position)] ^= 1 << bits
        (path / CHUNK_FILE).write_bytes(bytes(data))
        try:
            open_dataset(path)
        except UserFacingError:
            pass
        else:
            raise AssertionError("a flipped bit was read as valid")
        recovered = open_dataset(path, recover=True)  # never raises for damage: keeps a prefix
        assert recovered.problems and recovered.n_samples <= 90


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)
KEYS = ["format", "format_version", "channels", "rate_hz", "synchronous", "complete", "chunk_file",
        "n_samples", "n_chunks", "n_gaps", "files", "source", "name", "notes", "repaired"]  # fmt: skip


@profile(150)
@given(changes=st.dictionaries(st.sampled_from(KEYS), json_values, min_size=1, max_size=3))
def test_a_manifest_is_accepted_whole_or_refused_in_one_line(changes, tmp_path_factory):
    base = tmp_path_factory.getbasetemp() / "manifest_base"
    if not base.exists():
        _record(base, ["float32"], [20], 10)
    manifest = json.loads((base / MANIFEST_NAME).read_text())
    manifest.update(changes)
    try:
        checked = check_manifest(manifest, "m")
    except UserFacingError as exc:
        assert "\n" not in str(exc)
        return
    # accepted: every field a reader uses has its type
    assert isinstance(checked["rate_hz"], int | float) and not isinstance(checked["rate_hz"], bool)
    assert 0 < checked["rate_hz"] < float("inf")
    assert isinstance(checked["synchronous"], bool)
    assert any(c["name"] == "timestamp_us" and c["dtype"] == "int64" for c in checked["channels"])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "d"
        shutil.copytree(base, path)
        (path / MANIFEST_NAME).write_text(json.dumps(manifest))
        for recover in (False, True):
            try:
                open_dataset(path, recover=recover).summary()
            except UserFacingError:
                pass
        try:
            repair_dataset(path)
        except UserFacingError:
            pass
