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
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neurocf_common.atomic import (
    describe_os_error,
    fsync_directory,
    temporary_name,
    write_all,
    write_bytes_atomic,
    write_text_atomic,
)
from neurocf_common.errors import UserFacingError
from neurocf_common.files import GIB, MIB, check_input_file, confined, read_input_bytes, read_input_text
from training.data.chunks import (
    KIND_GAP,
    KIND_SAMPLES,
    Gap,
    decode_gap,
    decode_samples,
    encode_gap,
    encode_samples,
    scan_chunks,
    survey_tail,
)

FORMAT_NAME = "neuro-crazyflie-dataset"
FORMAT_VERSION = (
    2  # 2: a repair records what it lost and keeps the original manifest (docs/dataset-format.md)
)
READABLE_VERSIONS = (1, 2)
MAX_MANIFEST_BYTES = 16 * MIB
MAX_CHUNK_FILE_BYTES = 4 * GIB
MAX_RATE_HZ = 100_000.0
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
    try:
        text = json.dumps(content, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise UserFacingError(f"{path}: the manifest is not plain JSON ({exc})") from None
    write_text_atomic(path, text, "the dataset manifest")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_rate(value: object, where: str) -> float:
    """A sample rate: a real number (not a string or a boolean), finite, in (0, MAX_RATE_HZ]."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise UserFacingError(f"{where}: rate_hz must be a number of samples per second, not {value!r}")
    rate = float(value)
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise UserFacingError(f"{where}: rate_hz {value!r} is not a rate (0 < rate_hz <= {MAX_RATE_HZ:g})")
    return rate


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
    rate = check_rate(fields["rate_hz"], where)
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
        self.manifest = build_manifest(manifest_fields, str(self.path))
        self.manifest["flush_interval_s"] = flush_interval_s
        self.channels = [_channel(c, str(self.path)) for c in self.manifest["channels"]]
        self.flush_interval_s = flush_interval_s
        rate = self.manifest["rate_hz"]
        self.flush_samples = flush_samples or max(1, int(round(rate * flush_interval_s)))
        self._clock = clock
        self._failed: UserFacingError | None = None
        self._good_end = 0  # bytes of whole, fsynced chunks in the chunk file
        self._file = self._claim()
        self._pending: list[list[np.ndarray]] = []
        self._pending_rows = 0
        self._last_flush = clock()
        self.n_samples = 0
        self.n_chunks = 0
        self.gaps: list[Gap] = []

    def _claim(self):
        """Create the directory exclusively (or take an empty one) and the chunk file with O_EXCL, so two
        writers can never record into one dataset; then the opening manifest."""
        not_empty = f"{self.path}: already exists and is not an empty directory; not overwriting"
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            os.mkdir(self.path)
        except FileExistsError:
            if not self.path.is_dir() or any(self.path.iterdir()):
                raise UserFacingError(not_empty) from None
        except OSError as exc:
            raise UserFacingError(
                f"{self.path}: cannot create the dataset: {describe_os_error(exc)}"
            ) from None
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND | os.O_CLOEXEC
        try:
            descriptor = os.open(self.path / CHUNK_FILE, flags, 0o666)
        except FileExistsError:
            raise UserFacingError(not_empty + " (another recording took it)") from None
        except OSError as exc:
            raise UserFacingError(
                f"{self.path}: cannot create the dataset: {describe_os_error(exc)}"
            ) from None
        handle = os.fdopen(descriptor, "ab", buffering=0)
        try:
            _write_json_atomically(self.path / MANIFEST_NAME, self.manifest)
        except BaseException:
            handle.close()
            raise
        return handle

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
        if self._failed is not None:
            raise self._failed
        descriptor = self._file.fileno()
        try:
            write_all(descriptor, blob)
            os.fsync(descriptor)
        except OSError as exc:
            try:  # no torn chunk at the end: the file holds exactly the whole chunks written before
                os.ftruncate(descriptor, self._good_end)
            except OSError:
                pass
            seconds = self.n_samples / self.manifest["rate_hz"]
            self._failed = UserFacingError(
                f"{self.path}: cannot write chunk {self.n_chunks} ({describe_os_error(exc)}); the "
                f"{self.n_samples} samples ({seconds:.1f} s) before it are kept in {self.n_chunks} whole "
                f"chunks in {self.path / CHUNK_FILE} and the dataset is left unclosed: free some space, then "
                f"`groundstation dataset repair {self.path}` closes it"
            )
            raise self._failed from None
        self._good_end += len(blob)
        self.n_chunks += 1

    @property
    def failed(self) -> UserFacingError | None:
        """The write error that stopped this writer (its dataset stays unclosed), or None."""
        return self._failed

    def close(self) -> None:
        """Write what is pending and complete the manifest. After a failed write the dataset is left
        unclosed (it reads as an interrupted recording, never as a valid one) and nothing more is tried."""
        if self._file.closed:
            return
        try:
            if self._failed is None:
                self.flush()
        finally:
            self._file.close()
        if self._failed is not None:
            return
        try:
            _complete_manifest(self.path, self.manifest, self.n_samples, self.n_chunks, len(self.gaps))
        except UserFacingError as exc:
            raise UserFacingError(
                f"{self.path}: every chunk is written ({self.n_samples} samples) but the closing manifest is "
                f"not ({exc}); the dataset reads as unclosed until `groundstation dataset repair "
                f"{self.path}` closes it"
            ) from None

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


@contextmanager
def staged_dataset(out_dir: str | Path) -> Iterator[Path]:
    """A hidden directory beside ``out_dir`` to write a whole dataset into; renamed to ``out_dir`` when
    the block ends, removed if it fails. A dataset written in one go (an import, a synthetic flight) is
    thus there complete or not at all."""
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise UserFacingError(f"{out_dir}: already exists and is not an empty directory; not overwriting")
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserFacingError(f"{out_dir.parent}: cannot create: {describe_os_error(exc)}") from None
    stage = temporary_name(out_dir)
    try:
        yield stage
        try:
            os.rename(stage, out_dir)  # onto a missing or an empty directory
            fsync_directory(out_dir.parent)
        except OSError as exc:
            raise UserFacingError(
                f"{out_dir}: cannot put the dataset in place: {describe_os_error(exc)}"
            ) from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)


def write_dataset(out_dir: str | Path, manifest_fields: Mapping, columns: Mapping[str, np.ndarray]) -> Path:
    """A complete dataset from columns in memory, atomically (``staged_dataset``)."""
    out_dir = Path(out_dir)
    with staged_dataset(out_dir) as stage:
        with DatasetWriter(stage, manifest_fields) as writer:
            writer.append(columns)
    return out_dir


def _complete_manifest(
    path: Path, manifest: dict, n_samples: int, n_chunks: int, n_gaps: int, **extra
) -> dict:
    name = manifest.get("chunk_file", CHUNK_FILE)
    chunk_path = path / name
    manifest = dict(manifest)
    manifest.update(
        complete=True,
        n_samples=n_samples,
        n_chunks=n_chunks,
        n_gaps=n_gaps,
        closed_at=_now_iso(),
        files={name: {"bytes": chunk_path.stat().st_size, "sha256": _sha256(chunk_path)}},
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
            "loss": loss_of(self.manifest),
            "notes": self.manifest.get("notes", ""),
        }


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def _count(manifest: dict, key: str, where: str) -> int:
    value = manifest.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise UserFacingError(f"{where}: damaged manifest ({key} is {value!r}, not a count)")
    return value


def closing_record(manifest: dict) -> dict | None:
    """``{"bytes", "sha256"}`` recorded for the chunk file when the dataset was closed (None if unclosed)."""
    if not manifest.get("complete"):
        return None
    return manifest["files"][manifest.get("chunk_file", CHUNK_FILE)]


def check_manifest(manifest: object, where: str | Path) -> dict:
    """``manifest`` if it is a readable manifest of format version 1 or 2 (every field the readers use
    has its type and range); otherwise one UserFacingError naming the field."""
    where = str(where)
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT_NAME:
        raise UserFacingError(f"{where}: not a {FORMAT_NAME} manifest")
    version = manifest.get("format_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise UserFacingError(
            f"{where}: format version {version!r}; this reader knows {', '.join(map(str, READABLE_VERSIONS))}"
        )
    missing = [k for k in ("source", "channels", "rate_hz", "synchronous") if k not in manifest]
    if missing or not isinstance(manifest["channels"], list) or not isinstance(manifest["source"], dict):
        raise UserFacingError(f"{where}: damaged manifest (missing or malformed: {missing or 'channels'})")
    if not isinstance(manifest["source"].get("kind"), str):
        raise UserFacingError(f"{where}: damaged manifest (source.kind is not a name)")
    if not manifest["channels"] or not all(isinstance(c, Mapping) for c in manifest["channels"]):
        raise UserFacingError(f"{where}: damaged manifest (channels must be a list of {{name, dtype, unit}})")
    channels = [_channel(c, where) for c in manifest["channels"]]
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        raise UserFacingError(f"{where}: channel names repeat: {names}")
    times = [c for c in channels if c.name == TIME_CHANNEL]
    if not times or times[0].dtype != "int64":
        raise UserFacingError(f"{where}: the channels must include {TIME_CHANNEL!r} as int64 (µs)")
    check_rate(manifest["rate_hz"], where)
    for key in ("synchronous", "complete"):
        if key in manifest and not isinstance(manifest[key], bool):
            raise UserFacingError(f"{where}: {key} must be true or false, not {manifest[key]!r}")
    for key in ("name", "notes"):
        if manifest.get(key) is not None and not isinstance(manifest[key], str):
            raise UserFacingError(f"{where}: {key} must be text, not {manifest[key]!r}")
    chunk_file = manifest.get("chunk_file", CHUNK_FILE)
    if not isinstance(chunk_file, str) or not chunk_file:
        raise UserFacingError(f"{where}: chunk_file {chunk_file!r} is not a file name")
    if Path(chunk_file).is_absolute() or ".." in Path(chunk_file).parts:
        raise UserFacingError(f"{where}: chunk_file {chunk_file!r} points outside the directory; refused")
    if manifest.get("complete"):
        for key in ("n_samples", "n_chunks", "n_gaps"):
            _count(manifest, key, where)
        files = manifest.get("files")
        record = files.get(chunk_file) if isinstance(files, dict) else None
        if not isinstance(record, dict) or not isinstance(record.get("sha256"), str):
            raise UserFacingError(f"{where}: damaged manifest (no size and sha256 recorded for {chunk_file})")
        _count(record, "bytes", where)
    if "repaired" in manifest and not isinstance(manifest["repaired"], dict):
        raise UserFacingError(f"{where}: damaged manifest (repaired is not a record)")
    return manifest


def read_manifest(path: Path) -> dict:
    path = Path(path)
    manifest_path = path / MANIFEST_NAME
    if not path.is_dir():
        if not path.exists() and not path.is_symlink():
            raise UserFacingError(f"{path}: not a dataset directory (no such file or directory)")
        raise UserFacingError(f"{path}: not a dataset directory")
    if not manifest_path.exists() and not manifest_path.is_symlink():
        raise UserFacingError(f"{manifest_path}: missing: {path} is not a dataset")
    text = read_input_text(manifest_path, "a dataset manifest", MAX_MANIFEST_BYTES)
    try:
        manifest = json.loads(text, parse_constant=_refuse_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError is a ValueError
        raise UserFacingError(f"{manifest_path}: not valid JSON ({exc})") from None
    return check_manifest(manifest, manifest_path)


def _chunk_path(path: Path, manifest: dict) -> Path:
    return confined(path, manifest.get("chunk_file", CHUNK_FILE), "the manifest's chunk_file")


def _read_chunks(chunk_path: Path, max_bytes: int) -> bytes:
    return read_input_bytes(chunk_path, "the dataset's chunk file", max_bytes)


def _present(path: Path) -> bool:
    return path.exists() or path.is_symlink()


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
    chunk_path = _chunk_path(path, manifest)
    if not _present(chunk_path):
        raise UserFacingError(f"{chunk_path}: missing: the dataset has no samples file")
    record = closing_record(manifest)
    changed = f"{chunk_path}: size or sha256 differs from the manifest (file changed after closing)"
    advice = f"`groundstation dataset repair {path}` says what was lost"
    size = check_input_file(chunk_path, "the dataset's chunk file", MAX_CHUNK_FILE_BYTES).st_size
    if record is not None and not recover and size != record["bytes"]:
        raise UserFacingError(f"{changed}: {size} bytes, {record['bytes']} recorded at closing; {advice}")
    data = _read_chunks(chunk_path, MAX_CHUNK_FILE_BYTES if recover or record is None else record["bytes"])
    dtypes = [_channel(c, str(path / MANIFEST_NAME)).numpy_dtype for c in manifest["channels"]]
    scan = scan_chunks(data, dtypes)
    problems = []
    repair = f"run `groundstation dataset repair {path}` to keep every whole chunk"
    if scan.problem:
        problem = f"{chunk_path}: {scan.problem}; {len(data) - scan.valid_end} bytes after it unread"
        if not recover:
            raise UserFacingError(f"{problem} ({repair})")
        problems.append(problem)
    if record is None:
        problem = f"{path}: recording was not closed (interrupted?)"
        if not recover:
            raise UserFacingError(f"{problem}; {repair}")
        problems.append(problem)
    elif record["sha256"] != hashlib.sha256(data).hexdigest() or record["bytes"] != len(data):
        if not recover:
            raise UserFacingError(f"{changed}; {advice}")
        problems.append(changed)
    dataset = _assemble(path, manifest, scan.chunks, problems)
    if record is not None and not problems and manifest.get("n_samples") != dataset.n_samples:
        claimed = manifest.get("n_samples")
        raise UserFacingError(
            f"{path / MANIFEST_NAME}: says {claimed} samples, chunks hold {dataset.n_samples}"
        )
    return dataset


def loss_of(manifest: Mapping) -> str | None:
    """What a repair recorded as lost, in words, or None when no repair lost anything (or none ran).
    A version-1 repair of a closed dataset re-recorded the digest without saying what went: flagged too."""
    repaired = manifest.get("repaired")
    if not isinstance(repaired, Mapping):
        return None
    lost = repaired.get("lost")
    at = repaired.get("at", "?")
    if isinstance(lost, Mapping):
        samples, chunks = lost.get("samples") or 0, lost.get("chunks") or 0
        if not samples and not chunks and not lost.get("content_changed"):
            return None
        seconds = float(lost.get("seconds") or 0.0)
        original = repaired.get("original_manifest")
        kept = f"; the manifest before it is {original}" if original else ""
        return f"repaired {at} losing {samples} samples ({seconds:.2f} s) in {chunks} chunks{kept}"
    if repaired.get("was_complete"):
        return (
            f"repaired {at} after its content changed, by a version that did not record what was lost "
            f"({repaired.get('problem')})"
        )
    return None


def verify_dataset(path: str | Path) -> tuple[Dataset | None, list[str]]:
    """Full verification: (the dataset, []) when every chunk and the recorded digest and counts hold and
    no repair lost data; otherwise (the dataset or None, what is wrong)."""
    try:
        dataset = open_dataset(path)
    except UserFacingError as exc:
        return None, [str(exc)]
    loss = loss_of(dataset.manifest)
    return dataset, [f"{Path(path)}: {loss}"] if loss else []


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
    lost_samples: int = 0  # rows the manifest recorded (or intact chunks after the damage hold) that go
    lost_chunks: int = 0
    lost_seconds: float = 0.0
    torn_samples: int | None = None  # rows a torn last chunk announced (a recording killed mid-write)
    content_changed: bool = False  # a closed dataset's chunk file no longer matches its recorded digest
    needs_acceptance: bool = False  # closing it loses recorded data: only with accept_loss
    applied: bool = True  # False: refused for want of accept_loss, nothing touched
    original_manifest: Path | None = None  # the manifest as it was before the repair

    @property
    def changed(self) -> bool:
        return self.applied and (self.dropped_bytes > 0 or not self.was_complete or self.problem is not None)

    @property
    def verified(self) -> bool:
        return self.was_complete and self.problem is None

    def loss_text(self) -> str:
        text = f"{self.lost_samples} samples ({self.lost_seconds:.2f} s) in {self.lost_chunks} chunks"
        return text + (" and the recorded content changed" if self.content_changed else "")

    def to_json(self) -> dict:
        return {
            "path": str(self.path),
            "was_complete": self.was_complete,
            "verified": self.verified,
            "changed": self.changed,
            "applied": self.applied,
            "needs_acceptance": self.needs_acceptance,
            "chunks_kept": self.chunks_kept,
            "samples_kept": self.samples_kept,
            "gaps_kept": self.gaps_kept,
            "lost": {
                "samples": self.lost_samples,
                "seconds": self.lost_seconds,
                "chunks": self.lost_chunks,
                "content_changed": self.content_changed,
                "torn_samples": self.torn_samples,
            },
            "dropped_bytes": self.dropped_bytes,
            "dropped_file": str(self.dropped_file) if self.dropped_file else None,
            "original_manifest": str(self.original_manifest) if self.original_manifest else None,
            "problem": self.problem,
        }


def _free_name(path: Path, stem: str) -> Path:
    counter = 0
    while _present(path / f"{stem}-{counter}"):
        counter += 1
    return path / f"{stem}-{counter}"


def repair_dataset(path: str | Path, accept_loss: bool = False) -> RepairReport:
    """Close an interrupted or damaged recording at its last whole chunk: the tail after it is moved to
    ``samples.chunks.tail-<n>``, the manifest as it was is kept as ``manifest.json.orig-<n>`` and the new
    one completed with a ``repaired`` record of what was lost.

    Closing an interrupted recording whose only damage is its torn last chunk (what a kill leaves) loses
    nothing it had recorded. Anything else loses recorded data: a closed dataset whose chunk file no longer
    matches its digest (cut short, emptied, deleted, altered) or intact chunks after a damaged one. Such a
    repair is only done with ``accept_loss``; without it the report says what would go and nothing changes.
    """
    path = Path(path)
    manifest = read_manifest(path)
    chunk_path = _chunk_path(path, manifest)
    exists = _present(chunk_path)
    data = _read_chunks(chunk_path, MAX_CHUNK_FILE_BYTES) if exists else b""
    dtypes = [_channel(c, str(path / MANIFEST_NAME)).numpy_dtype for c in manifest["channels"]]
    scan = scan_chunks(data, dtypes)
    was_complete = bool(manifest.get("complete"))
    n_samples = sum(c.n_samples for c in scan.chunks if c.kind == KIND_SAMPLES)
    n_gaps = sum(1 for c in scan.chunks if c.kind == KIND_GAP)
    n_chunks = len(scan.chunks)
    dropped = len(data) - scan.valid_end
    tail = survey_tail(data, scan.valid_end, dtypes) if scan.problem else None
    problem = scan.problem
    rate = float(manifest["rate_hz"])
    lost_samples = lost_chunks = 0
    content_changed = False
    if was_complete:
        record = closing_record(manifest)
        digest_ok = record["bytes"] == len(data) and record["sha256"] == hashlib.sha256(data).hexdigest()
        counts_ok = (manifest["n_samples"], manifest["n_chunks"]) == (n_samples, n_chunks)
        if digest_ok and counts_ok and not scan.problem:
            return RepairReport(path, True, n_chunks, n_samples, n_gaps, 0, None, None)
        content_changed = not digest_ok
        lost_samples = max(0, manifest["n_samples"] - n_samples)
        lost_chunks = max(0, manifest["n_chunks"] - n_chunks)
        if not exists:
            problem = f"{chunk_path.name} is missing"
        elif problem is None and content_changed:
            problem = (
                f"{chunk_path.name} holds {len(data)} bytes of whole chunks where {record['bytes']} were "
                "recorded at closing (cut short or altered)"
            )
        elif problem is None:
            problem = "the manifest's sample or chunk count disagrees with the chunks (edited?)"
        needs_acceptance = content_changed
    else:
        if tail is not None:
            lost_samples, lost_chunks = tail.whole_samples, tail.whole_chunks
        needs_acceptance = lost_chunks > 0
    report = RepairReport(
        path,
        was_complete,
        n_chunks,
        n_samples,
        n_gaps,
        dropped,
        None,
        problem,
        lost_samples=lost_samples,
        lost_chunks=lost_chunks,
        lost_seconds=round(lost_samples / rate, 6),
        torn_samples=tail.torn_samples if tail is not None else None,
        content_changed=content_changed,
        needs_acceptance=needs_acceptance,
        applied=False,
    )
    if needs_acceptance and not accept_loss:
        return report
    # The order keeps every step recoverable: the dropped bytes and the old manifest are safe on disk
    # before the chunk file is cut and the new manifest replaces the old one.
    dropped_file = None
    if dropped:
        dropped_file = _free_name(path, f"{chunk_path.name}.tail")
        write_bytes_atomic(dropped_file, data[scan.valid_end :], "the dropped tail")
    original = _free_name(path, f"{MANIFEST_NAME}.orig")
    write_bytes_atomic(original, (path / MANIFEST_NAME).read_bytes(), "the original manifest")
    try:
        if dropped:
            with chunk_path.open("r+b") as handle:
                handle.truncate(scan.valid_end)
                os.fsync(handle.fileno())
        elif not exists:
            write_bytes_atomic(chunk_path, b"", "an empty chunk file")
    except OSError as exc:
        raise UserFacingError(
            f"{chunk_path}: cannot cut the damaged tail: {describe_os_error(exc)}"
        ) from None
    repaired = {
        "at": _now_iso(),
        "was_complete": was_complete,
        "dropped_bytes": dropped,
        "dropped_file": dropped_file.name if dropped_file else None,
        "problem": problem,
        "original_manifest": original.name,
        "accepted_loss": bool(needs_acceptance),
        "lost": report.to_json()["lost"],
    }
    manifest = {**manifest, "format_version": FORMAT_VERSION}
    _complete_manifest(path, manifest, n_samples, n_chunks, n_gaps, repaired=repaired)
    return RepairReport(
        **{
            **report.__dict__,
            "dropped_file": dropped_file,
            "applied": True,
            "original_manifest": original,
        }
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
