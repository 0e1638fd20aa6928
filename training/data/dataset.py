"""The one on-disk dataset: a directory with ``manifest.json`` and an append-only chunk file.

Life cycle (see docs/dataset-format.md for every field):

1. ``DatasetWriter`` writes the manifest with ``"complete": false`` (atomically: temp file + rename), then
   appends chunks to ``samples.chunks``; every chunk is flushed and fsynced, and one is written at least
   every ``flush_interval_s`` (0.5 s) of wall-clock time or ``flush_samples`` rows, whichever comes first.
   A recording killed at any instant therefore loses at most the last partial chunk.
2. ``close()`` completes the manifest (sample, chunk and gap counts, size and sha256 of the chunk file,
   ``"complete": true``), again atomically.
3. ``open_dataset`` verifies everything and refuses (UserFacingError) a bad chunk, a digest mismatch or an
   unclosed recording unless ``recover=True``; ``repair_dataset`` turns an unclosed or damaged recording
   into a closed one holding every whole chunk, moving the dropped tail into a side file (nothing lost).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data.chunks import (
    KIND_GAP,
    Gap,
    decode_gap,
    decode_samples,
    encode_gap,
    encode_samples,
    scan_chunks,
)

FORMAT_NAME = "neuro-crazyflie-dataset"
FORMAT_VERSION = 1
MANIFEST_NAME = "manifest.json"
CHUNK_FILE = "samples.chunks"
SOURCE_KINDS = ("usd", "appchannel", "logblocks", "synthetic")
DTYPES = {
    "int8": "i1",
    "uint8": "u1",
    "int16": "<i2",
    "uint16": "<u2",
    "int32": "<i4",
    "uint32": "<u4",
    "int64": "<i8",
    "uint64": "<u8",
    "float16": "<f2",
    "float32": "<f4",
    "float64": "<f8",
}
TIME_CHANNEL = "timestamp_us"
_REQUIRED_FIELDS = ("source_kind", "channels", "rate_hz", "synchronous")
_OPTIONAL_FIELDS = ("name", "source_files", "firmware_version", "toc_crc", "start_time", "notes")


@dataclass(frozen=True)
class Channel:
    name: str
    dtype: str  # a key of DTYPES
    unit: str = ""

    @property
    def numpy_dtype(self) -> np.dtype:
        return np.dtype(DTYPES[self.dtype])

    def to_json(self) -> dict:
        return {"name": self.name, "dtype": self.dtype, "unit": self.unit}


def _channel(spec, where: str) -> Channel:
    if isinstance(spec, Channel):
        channel = spec
    elif isinstance(spec, Mapping):
        channel = Channel(str(spec.get("name", "")), str(spec.get("dtype", "")), str(spec.get("unit", "")))
    else:
        name, dtype, *unit = spec
        channel = Channel(str(name), str(dtype), str(unit[0]) if unit else "")
    if not channel.name:
        raise UserFacingError(f"{where}: a channel has no name")
    if channel.dtype not in DTYPES:
        raise UserFacingError(f"{where}: channel {channel.name!r} has unknown dtype {channel.dtype!r}")
    return channel


def _now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _write_json_atomically(path: Path, content: dict) -> None:
    temporary = path.with_name(path.name + ".tmp")
    with temporary.open("w") as handle:
        json.dump(content, handle, indent=2)
        handle.write("\n")
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)
    _fsync_directory(path.parent)


def _fsync_directory(directory: Path) -> None:
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def build_manifest(fields: Mapping, where: str) -> dict:
    """Validate the writer's manifest fields and lay out the opening manifest."""
    unknown = set(fields) - set(_REQUIRED_FIELDS) - set(_OPTIONAL_FIELDS)
    if unknown:
        raise UserFacingError(f"{where}: unknown manifest fields {sorted(unknown)}")
    missing = [k for k in _REQUIRED_FIELDS if k not in fields]
    if missing:
        raise UserFacingError(f"{where}: manifest fields missing: {missing}")
    if fields["source_kind"] not in SOURCE_KINDS:
        raise UserFacingError(
            f"{where}: source_kind must be one of {SOURCE_KINDS}, not {fields['source_kind']!r}"
        )
    channels = [_channel(c, where) for c in fields["channels"]]
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        raise UserFacingError(f"{where}: channel names repeat: {names}")
    if TIME_CHANNEL not in names:
        raise UserFacingError(f"{where}: the channels must include {TIME_CHANNEL!r} (int64, µs)")
    rate = float(fields["rate_hz"])
    if not rate > 0:
        raise UserFacingError(f"{where}: rate_hz must be positive, not {fields['rate_hz']!r}")
    files = [f if isinstance(f, Mapping) else {"name": str(f)} for f in fields.get("source_files", [])]
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "name": fields.get("name"),
        "complete": False,
        "source": {"kind": fields["source_kind"], "files": [dict(f) for f in files]},
        "firmware": {"version": fields.get("firmware_version"), "toc_crc": fields.get("toc_crc")},
        "channels": [c.to_json() for c in channels],
        "rate_hz": rate,
        "synchronous": bool(fields["synchronous"]),
        "start_time": fields.get("start_time") or _now_iso(),
        "notes": str(fields.get("notes", "")),
        "chunk_file": CHUNK_FILE,
    }


class DatasetWriter:
    """Records a dataset; ``append`` buffers rows and writes a fsynced chunk every ``flush_interval_s`` of
    wall-clock time or ``flush_samples`` rows. ``mark_gap`` records missing samples as such."""

    def __init__(
        self,
        path: str | Path,
        manifest_fields: Mapping,
        flush_interval_s: float = 0.5,
        flush_samples: int | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise UserFacingError(
                f"{self.path}: already exists and is not an empty directory; not overwriting"
            )
        self.manifest = build_manifest(manifest_fields, str(self.path))
        self.manifest["flush_interval_s"] = flush_interval_s
        self.channels = [_channel(c, str(self.path)) for c in self.manifest["channels"]]
        self.flush_interval_s = flush_interval_s
        rate = self.manifest["rate_hz"]
        self.flush_samples = flush_samples or max(1, int(round(rate * flush_interval_s)))
        self._clock = clock
        self.path.mkdir(parents=True, exist_ok=True)
        _write_json_atomically(self.path / MANIFEST_NAME, self.manifest)
        self._file = (self.path / CHUNK_FILE).open("ab")
        _fsync_directory(self.path)
        self._pending: list[list[np.ndarray]] = []
        self._pending_rows = 0
        self._last_flush = clock()
        self.n_samples = 0
        self.n_chunks = 0
        self.gaps: list[Gap] = []

    def append(self, columns: Mapping[str, np.ndarray]) -> None:
        """Rows for every channel (same length); converted to the channel dtypes without unsafe casts."""
        names = [c.name for c in self.channels]
        if set(columns) != set(names):
            missing, extra = sorted(set(names) - set(columns)), sorted(set(columns) - set(names))
            raise ValueError(
                f"{self.path}: append needs exactly the channels; missing {missing}, extra {extra}"
            )
        arrays = []
        for channel in self.channels:
            values = np.atleast_1d(np.asarray(columns[channel.name]))
            try:
                arrays.append(values.astype(channel.numpy_dtype, casting="same_kind"))
            except TypeError:
                what = f"channel {channel.name!r} ({channel.dtype})"
                raise ValueError(f"{self.path}: {what} cannot hold {values.dtype} values") from None
        lengths = {len(a) for a in arrays}
        if len(lengths) != 1:
            raise ValueError(f"{self.path}: columns of different lengths {sorted(lengths)}")
        self._pending.append(arrays)
        self._pending_rows += lengths.pop()
        self.poll()

    def poll(self) -> None:
        """Write the pending rows if the flush interval or row count is reached (call it from idle loops)."""
        if self._pending_rows and (
            self._pending_rows >= self.flush_samples
            or self._clock() - self._last_flush >= self.flush_interval_s
        ):
            self.flush()

    def flush(self) -> None:
        if self._pending_rows:
            columns = [np.concatenate(parts) for parts in zip(*self._pending, strict=True)]
            # A large append still lands as chunks of at most flush_samples rows.
            for start in range(0, self._pending_rows, self.flush_samples):
                piece = [c[start : start + self.flush_samples] for c in columns]
                self._write_chunk(encode_samples(self.n_chunks, piece))
                self.n_samples += len(piece[0])
            self._pending, self._pending_rows = [], 0
        self._last_flush = self._clock()

    def mark_gap(
        self,
        reason: str,
        missing_samples: int | None = None,
        t_from_us: int | None = None,
        t_to_us: int | None = None,
    ) -> Gap:
        """Record that samples are missing before the next appended row (e.g. app-channel sequence jump)."""
        self.flush()
        gap = Gap(self.n_samples, reason, missing_samples, t_from_us, t_to_us)
        self._write_chunk(encode_gap(self.n_chunks, gap))
        self.gaps.append(gap)
        return gap

    def _write_chunk(self, blob: bytes) -> None:
        self._file.write(blob)
        self._file.flush()
        os.fsync(self._file.fileno())
        self.n_chunks += 1

    def close(self) -> None:
        if self._file.closed:
            return
        self.flush()
        self._file.close()
        _complete_manifest(self.path, self.manifest, self.n_samples, self.n_chunks, len(self.gaps))

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _complete_manifest(
    path: Path, manifest: dict, n_samples: int, n_chunks: int, n_gaps: int, **extra
) -> dict:
    chunk_path = path / CHUNK_FILE
    manifest = dict(manifest)
    manifest.update(
        complete=True,
        n_samples=n_samples,
        n_chunks=n_chunks,
        n_gaps=n_gaps,
        closed_at=_now_iso(),
        files={CHUNK_FILE: {"bytes": chunk_path.stat().st_size, "sha256": _sha256(chunk_path)}},
        **extra,
    )
    _write_json_atomically(path / MANIFEST_NAME, manifest)
    return manifest


# ---------------------------------------------------------------------------------------------- reading


@dataclass
class Dataset:
    """A dataset in memory: the manifest, the channels and their columns (read-only numpy arrays)."""

    path: Path | None
    manifest: dict
    channels: list[Channel]
    _columns: dict[str, np.ndarray]
    gaps: list[Gap] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  # what recover=True skipped

    @property
    def rate_hz(self) -> float:
        return float(self.manifest["rate_hz"])

    @property
    def synchronous(self) -> bool:
        return bool(self.manifest["synchronous"])

    @property
    def source_kind(self) -> str:
        return self.manifest["source"]["kind"]

    @property
    def name(self) -> str:
        return self.manifest.get("name") or (self.path.name if self.path else "dataset")

    @property
    def n_samples(self) -> int:
        return len(self._columns[TIME_CHANNEL])

    def columns(self) -> dict[str, np.ndarray]:
        return dict(self._columns)

    def summary(self) -> dict:
        t = self._columns[TIME_CHANNEL]
        return {
            "path": str(self.path) if self.path else None,
            "name": self.name,
            "complete": self.manifest.get("complete", False),
            "source": self.manifest["source"],
            "rate_hz": self.rate_hz,
            "synchronous": self.synchronous,
            "n_samples": self.n_samples,
            "duration_s": float((t[-1] - t[0]) * 1e-6) if len(t) > 1 else 0.0,
            "channels": [c.to_json() for c in self.channels],
            "gaps": [g.to_json() for g in self.gaps],
            "problems": list(self.problems),
            "notes": self.manifest.get("notes", ""),
        }


def read_manifest(path: Path) -> dict:
    manifest_path = path / MANIFEST_NAME
    if not path.is_dir():
        raise UserFacingError(f"{path}: not a dataset directory")
    try:
        manifest = json.loads(manifest_path.read_text())
    except FileNotFoundError:
        raise UserFacingError(f"{manifest_path}: missing: {path} is not a dataset") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserFacingError(f"{manifest_path}: not valid JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT_NAME:
        raise UserFacingError(f"{manifest_path}: not a {FORMAT_NAME} manifest")
    if manifest.get("format_version") != FORMAT_VERSION:
        version = manifest.get("format_version")
        raise UserFacingError(
            f"{manifest_path}: format version {version!r}; this reader knows {FORMAT_VERSION}"
        )
    missing = [k for k in ("source", "channels", "rate_hz", "synchronous") if k not in manifest]
    if missing or not isinstance(manifest["channels"], list) or not isinstance(manifest["source"], dict):
        raise UserFacingError(
            f"{manifest_path}: damaged manifest (missing or malformed: {missing or 'channels'})"
        )
    return manifest


def _assemble(path: Path, manifest: dict, chunks, problems: list[str]) -> Dataset:
    channels = [_channel(c, str(path / MANIFEST_NAME)) for c in manifest["channels"]]
    dtypes = [c.numpy_dtype for c in channels]
    parts: list[list[np.ndarray]] = [[] for _ in channels]
    gaps = []
    for chunk in chunks:
        if chunk.kind == KIND_GAP:
            gaps.append(decode_gap(chunk))
            continue
        for k, column in enumerate(decode_samples(chunk, dtypes)):
            parts[k].append(column)
    columns = {}
    for channel, dtype, pieces in zip(channels, dtypes, parts, strict=True):
        column = np.concatenate(pieces) if pieces else np.empty(0, dtype=dtype)
        column.setflags(write=False)
        columns[channel.name] = column
    return Dataset(path, manifest, channels, columns, gaps, problems)


def open_dataset(path: str | Path, recover: bool = False) -> Dataset:
    """Read and verify a dataset. Refuses damage and unclosed recordings unless ``recover=True``, which
    keeps every whole chunk before the first problem and lists what it skipped in ``Dataset.problems``."""
    path = Path(path)
    manifest = read_manifest(path)
    chunk_path = path / manifest.get("chunk_file", CHUNK_FILE)
    try:
        data = chunk_path.read_bytes()
    except FileNotFoundError:
        raise UserFacingError(f"{chunk_path}: missing: the dataset has no samples file") from None
    dtypes = [_channel(c, str(path / MANIFEST_NAME)).numpy_dtype for c in manifest["channels"]]
    scan = scan_chunks(data, dtypes)
    problems = []
    advice = f"run `groundstation dataset repair {path}` to keep every whole chunk"
    if scan.problem:
        problem = f"{chunk_path}: {scan.problem}; {len(data) - scan.valid_end} bytes after it unread"
        if not recover:
            raise UserFacingError(f"{problem} ({advice})")
        problems.append(problem)
    if not manifest.get("complete"):
        problem = f"{path}: recording was not closed (interrupted?)"
        if not recover:
            raise UserFacingError(f"{problem}; {advice}")
        problems.append(problem)
    else:
        expected = manifest.get("files", {}).get(CHUNK_FILE, {})
        digest = hashlib.sha256(data).hexdigest()
        if expected.get("sha256") != digest or expected.get("bytes") != len(data):
            problem = f"{chunk_path}: size or sha256 differs from the manifest (file changed after closing)"
            if not recover:
                raise UserFacingError(problem)
            problems.append(problem)
    dataset = _assemble(path, manifest, scan.chunks, problems)
    if manifest.get("complete") and not problems and manifest.get("n_samples") != dataset.n_samples:
        claimed = manifest.get("n_samples")
        raise UserFacingError(
            f"{path / MANIFEST_NAME}: says {claimed} samples, chunks hold {dataset.n_samples}"
        )
    return dataset


@dataclass(frozen=True)
class RepairReport:
    path: Path
    was_complete: bool
    chunks_kept: int
    samples_kept: int
    gaps_kept: int
    dropped_bytes: int
    dropped_file: Path | None  # where the dropped tail was moved (nothing is deleted)
    problem: str | None

    @property
    def changed(self) -> bool:
        return self.dropped_bytes > 0 or not self.was_complete

    def to_json(self) -> dict:
        return {
            "path": str(self.path),
            "was_complete": self.was_complete,
            "changed": self.changed,
            "chunks_kept": self.chunks_kept,
            "samples_kept": self.samples_kept,
            "gaps_kept": self.gaps_kept,
            "dropped_bytes": self.dropped_bytes,
            "dropped_file": str(self.dropped_file) if self.dropped_file else None,
            "problem": self.problem,
        }


def repair_dataset(path: str | Path) -> RepairReport:
    """Close an interrupted or damaged recording at its last whole chunk: the tail after it is moved to
    ``samples.chunks.tail-<n>`` and the manifest completed (with a ``repaired`` record)."""
    path = Path(path)
    manifest = read_manifest(path)
    chunk_path = path / CHUNK_FILE
    data = chunk_path.read_bytes() if chunk_path.exists() else b""
    dtypes = [_channel(c, str(path / MANIFEST_NAME)).numpy_dtype for c in manifest["channels"]]
    scan = scan_chunks(data, dtypes)
    was_complete = bool(manifest.get("complete"))
    n_samples = sum(c.n_samples for c in scan.chunks)
    n_gaps = sum(1 for c in scan.chunks if c.kind == KIND_GAP)
    dropped = len(data) - scan.valid_end
    dropped_file = None
    problem = scan.problem
    if was_complete and not scan.problem:
        digest_ok = (
            manifest.get("files", {}).get(CHUNK_FILE, {}).get("sha256") == hashlib.sha256(data).hexdigest()
        )
        if digest_ok:
            return RepairReport(path, True, len(scan.chunks), n_samples, n_gaps, 0, None, None)
        problem = "every chunk verifies but the file's sha256 differed from the manifest; digest re-recorded"
    if dropped:
        counter = 0
        while (path / f"{CHUNK_FILE}.tail-{counter}").exists():
            counter += 1
        dropped_file = path / f"{CHUNK_FILE}.tail-{counter}"
        dropped_file.write_bytes(data[scan.valid_end :])
        with chunk_path.open("r+b") as handle:
            handle.truncate(scan.valid_end)
            os.fsync(handle.fileno())
    elif not chunk_path.exists():
        chunk_path.write_bytes(b"")
    repaired = {
        "at": _now_iso(),
        "was_complete": was_complete,
        "dropped_bytes": dropped,
        "dropped_file": dropped_file.name if dropped_file else None,
        "problem": problem,
    }
    _complete_manifest(path, manifest, n_samples, len(scan.chunks), n_gaps, repaired=repaired)
    return RepairReport(
        path, was_complete, len(scan.chunks), n_samples, n_gaps, dropped, dropped_file, problem
    )


def dataset_in_memory(manifest_fields: Mapping, columns: Mapping[str, np.ndarray], where: str) -> Dataset:
    """A Dataset that never touched the disk (a usdlog read for training goes through this)."""
    manifest = build_manifest(manifest_fields, where)
    manifest["complete"] = True
    channels = [_channel(c, where) for c in manifest["channels"]]
    arrays = {}
    for channel in channels:
        column = np.asarray(columns[channel.name], dtype=channel.numpy_dtype).view()
        column.setflags(write=False)  # on a view: the caller's array stays writable
        arrays[channel.name] = column
    manifest["n_samples"] = len(arrays[TIME_CHANNEL])
    return Dataset(None, manifest, channels, arrays)
