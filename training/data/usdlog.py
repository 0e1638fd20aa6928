"""The Crazyflie µSD-card event log ("usdlog"), read and written exactly as the firmware lays it out.

Layout (all little-endian; see docs/usdlog.md)::

    u8  0xBC                       magic
    u16 version                    1 or 2
    u16 n_event_types
    per event type:
        u16 event id               0xFFFF = "fixedFrequency" (synchronous with the stabilizer loop)
        char name[] NUL-terminated
        u16 n_vars
        per variable: "group.name(t)" NUL-terminated, t a Python struct code (B b H h I i f e)
    records until the trailer:
        u16 event id
        timestamp                  v2: u64 µs (usecTimestamp); v1: u32 ms (FreeRTOS ticks at 1 kHz)
        values                     packed, in header order, no padding
    u32 zlib CRC32 of every preceding byte (written when logging stops; absent if power was cut)

The firmware writes the trailer only when logging is stopped cleanly, so a file that ends inside a record
(or at a record boundary with no trailer) is "truncated": the whole records are kept with a warning and
nothing can be verified. A file whose records tile exactly up to a 4-byte trailer that does not match is a
CRC failure: an error unless ``strict=False``.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.files import GIB, read_input_bytes

MAGIC = 0xBC
FIXED_FREQUENCY_ID = 0xFFFF
FIXED_FREQUENCY_NAME = "fixedFrequency"
SUPPORTED_VERSIONS = (1, 2)
# The largest log read. FAT32 allows 4 GiB, but the deck's logs are far smaller: the firmware patch's 500 Hz
# fixedFrequency event (about 30 float32 variables, 130 bytes a record) fills 1 GiB in over 4 hours,
# several times any battery's flight time.
MAX_USDLOG_BYTES = 1 * GIB

# struct code -> numpy little-endian dtype; the firmware emits B b H h I i f and e (fp16 event payloads).
TYPE_CODES = {
    "B": "u1",
    "b": "i1",
    "H": "<u2",
    "h": "<i2",
    "I": "<u4",
    "i": "<i4",
    "f": "<f4",
    "e": "<f2",
    "Q": "<u8",
    "q": "<i8",
    "d": "<f8",
}


class UsdLogWarning(UserWarning):
    """A usdlog was readable but something was off (truncated, unverifiable, CRC ignored)."""


@dataclass(frozen=True)
class UsdVariable:
    name: str  # firmware "group.name"
    type_code: str  # struct code

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(TYPE_CODES[self.type_code])


@dataclass(frozen=True)
class UsdEventType:
    event_id: int
    name: str
    variables: tuple[UsdVariable, ...]

    def record_dtype(self, version: int) -> np.dtype:
        """The packed on-disk record: id, timestamp, then the values in header order."""
        timestamp = "<u8" if version == 2 else "<u4"
        fields = [("_event_id", "<u2"), ("_timestamp", timestamp)]
        fields += [(v.name, v.dtype) for v in self.variables]
        return np.dtype(fields)  # numpy structured dtypes built from a list are packed (align=False)

    def record_size(self, version: int) -> int:
        return self.record_dtype(version).itemsize


@dataclass
class UsdLog:
    """A decoded usdlog: per event name a dict of columns, ``timestamp_us`` (int64) first."""

    path: Path
    version: int
    event_types: tuple[UsdEventType, ...]
    events: dict[str, dict[str, np.ndarray]]
    crc_ok: bool  # False: the trailer did not match or was absent (see ``warnings``)
    warnings: list[str] = field(default_factory=list)
    header_size: int = 0

    def event(self, name: str = FIXED_FREQUENCY_NAME) -> dict[str, np.ndarray]:
        if name not in self.events:
            raise UserFacingError(f"{self.path}: no event type {name!r} (has {sorted(self.events)})")
        return self.events[name]


# ---------------------------------------------------------------------------------------------- reading


def _parse_header(data: bytes, path: Path) -> tuple[int, tuple[UsdEventType, ...], int]:
    """Header -> (version, event types, offset of the first record). Raises on anything malformed."""
    if len(data) == 0:
        raise UserFacingError(
            f"{path}: empty file (0 bytes): the µSD deck created it but never wrote a header "
            "(logging was never started or the card was pulled at once)"
        )
    if data[0] != MAGIC:
        raise UserFacingError(f"{path}: not a Crazyflie usdlog (first byte 0x{data[0]:02X}, expected 0xBC)")
    if len(data) < 5:
        raise UserFacingError(f"{path}: truncated header ({len(data)} bytes; the fixed part alone is 5)")
    version, n_types = struct.unpack_from("<HH", data, 1)
    if version not in SUPPORTED_VERSIONS:
        raise UserFacingError(f"{path}: unknown usdlog version {version} (this reader knows 1 and 2)")
    offset = 5

    def take_u16(what: str) -> int:
        nonlocal offset
        if offset + 2 > len(data):
            raise UserFacingError(
                f"{path}: truncated header: file ends at byte {offset} while reading {what}"
            )
        (value,) = struct.unpack_from("<H", data, offset)
        offset += 2
        return value

    def take_string(what: str) -> str:
        nonlocal offset
        end = data.find(b"\0", offset)
        if end < 0:
            raise UserFacingError(f"{path}: truncated header: {what} at byte {offset} has no terminating NUL")
        try:
            text = data[offset:end].decode("ascii")
        except UnicodeDecodeError:
            raise UserFacingError(f"{path}: corrupt header: {what} at byte {offset} is not ASCII") from None
        offset = end + 1
        return text

    types = []
    for i in range(n_types):
        event_id = take_u16(f"the id of event type {i}")
        name = take_string(f"the name of event type {i}")
        n_vars = take_u16(f"the variable count of event {name!r}")
        variables = []
        for j in range(n_vars):
            spec = take_string(f"variable {j} of event {name!r}")
            if len(spec) < 4 or spec[-3] != "(" or spec[-1] != ")":
                raise UserFacingError(f"{path}: corrupt header: variable {spec!r} is not 'group.name(t)'")
            code = spec[-2]
            if code not in TYPE_CODES:
                raise UserFacingError(f"{path}: variable {spec!r} has unknown type code {code!r}")
            variables.append(UsdVariable(spec[:-3], code))
        names = [v.name for v in variables]
        if len(set(names)) != len(names):
            raise UserFacingError(f"{path}: event {name!r} lists a variable twice: {names}")
        types.append(UsdEventType(event_id, name, tuple(variables)))
    ids = [t.event_id for t in types]
    if len(set(ids)) != len(ids):
        raise UserFacingError(f"{path}: corrupt header: event ids repeat: {ids}")
    return version, tuple(types), offset


def _columns_from_records(records: np.ndarray, event: UsdEventType, version: int) -> dict[str, np.ndarray]:
    stamps = records["_timestamp"].astype(np.int64)
    columns = {"timestamp_us": stamps * 1000 if version == 1 else stamps}
    for var in event.variables:
        columns[var.name] = np.ascontiguousarray(records[var.name])
    return columns


def _tile_single(body: bytes, event: UsdEventType, version: int) -> tuple[np.ndarray, int, int | None]:
    """Whole records of a single-event body -> (records, bytes consumed, offset of first bad id or None)."""
    dtype = event.record_dtype(version)
    count = len(body) // dtype.itemsize
    records = np.frombuffer(body, dtype=dtype, count=count)
    bad = np.flatnonzero(records["_event_id"] != event.event_id)
    if bad.size:
        first = int(bad[0])
        return records[:first], first * dtype.itemsize, first * dtype.itemsize
    return records, count * dtype.itemsize, None


def _walk_mixed(
    body: bytes, types: tuple[UsdEventType, ...], version: int
) -> tuple[dict[int, list[bytes]], int, int | None]:
    """Record-by-record walk for logs mixing event types -> (raw records per id, consumed, bad offset)."""
    by_id = {t.event_id: t for t in types}
    sizes = {t.event_id: t.record_size(version) for t in types}
    raw: dict[int, list[bytes]] = {t.event_id: [] for t in types}
    offset = 0
    while offset + 2 <= len(body):
        (event_id,) = struct.unpack_from("<H", body, offset)
        if event_id not in by_id:
            return raw, offset, offset
        size = sizes[event_id]
        if offset + size > len(body):
            break
        raw[event_id].append(body[offset : offset + size])
        offset += size
    return raw, offset, None


def _decode_body(body: bytes, types: tuple[UsdEventType, ...], version: int):
    """-> (events by name, bytes consumed, offset of an unknown event id or None)."""
    if len(types) == 1:
        records, consumed, bad = _tile_single(body, types[0], version)
        return {types[0].name: _columns_from_records(records, types[0], version)}, consumed, bad
    raw, consumed, bad = _walk_mixed(body, types, version)
    events = {}
    for t in types:
        records = np.frombuffer(b"".join(raw[t.event_id]), dtype=t.record_dtype(version))
        events[t.name] = _columns_from_records(records, t, version)
    return events, consumed, bad


def _unknown_id_message(path: Path, data: bytes, offset: int, types: tuple[UsdEventType, ...]) -> str:
    (event_id,) = struct.unpack_from("<H", data, offset)
    declared = ", ".join(f"0x{t.event_id:04X}" for t in types)
    return f"{path}: unknown event id 0x{event_id:04X} at byte {offset} (the header declares {declared})"


def read_usdlog(path: str | Path, strict: bool = True) -> UsdLog:
    """Decode a usdlog file. Raises UserFacingError for unreadable files; warns (UsdLogWarning, also kept in
    ``UsdLog.warnings``) for truncation and, with ``strict=False``, for CRC mismatch and unknown event ids."""
    path = Path(path)
    data = read_input_bytes(path, "a µSD log", MAX_USDLOG_BYTES)
    return decode_usdlog(data, path, strict=strict)


def decode_usdlog(data: bytes, path: str | Path = "<memory>", strict: bool = True) -> UsdLog:
    path = Path(path)
    version, types, header_size = _parse_header(data, path)
    notes: list[str] = []
    crc_ok = False
    if len(data) >= header_size + 4:
        (stored,) = struct.unpack_from("<I", data, len(data) - 4)
        crc_ok = zlib.crc32(data[:-4]) == stored

    events, consumed, bad = _decode_body(data[header_size : len(data) - 4], types, version)
    region_len = len(data) - 4 - header_size
    tiles_to_trailer = bad is None and consumed == region_len
    if crc_ok and bad is not None:
        message = _unknown_id_message(path, data, header_size + bad, types)
        if strict:
            raise UserFacingError(message + " (read with strict=False to keep the records before it)")
        notes.append(message + "; kept the records before it")
    elif crc_ok and not tiles_to_trailer:
        raise UserFacingError(
            f"{path}: corrupt: the CRC matches but the records do not fill the file "
            f"(a partial record at byte {header_size + consumed} of {len(data) - 4})"
        )
    elif not crc_ok and tiles_to_trailer and region_len >= 0:
        message = f"{path}: CRC32 mismatch: the file was altered or damaged after it was written"
        if strict:
            raise UserFacingError(message + " (read with strict=False to get the data anyway)")
        notes.append(message + "; data returned unverified")
    elif not crc_ok:
        # No valid trailer where it should be: the file was cut (power loss, card pulled) or corrupted.
        events, consumed, bad = _decode_body(data[header_size:], types, version)
        if bad is not None:
            message = _unknown_id_message(path, data, header_size + bad, types)
            if strict:
                raise UserFacingError(message + " (read with strict=False to keep the records before it)")
            notes.append(message + "; kept the records before it")
        else:
            dropped = len(data) - header_size - consumed
            n_kept = sum(len(next(iter(cols.values()))) for cols in events.values())
            notes.append(
                f"{path}: truncated: no CRC trailer (logging was not stopped cleanly); kept {n_kept} whole "
                f"records, dropped {dropped} bytes of a partial last record; contents unverified"
            )
    for note in notes:
        warnings.warn(UsdLogWarning(note), stacklevel=3)
    return UsdLog(path, version, types, events, crc_ok, notes, header_size)


# ---------------------------------------------------------------------------------------------- writing


def encode_header(event_types: Sequence[UsdEventType], version: int = 2) -> bytes:
    if version not in SUPPORTED_VERSIONS:
        raise ValueError(f"usdlog version must be 1 or 2, not {version}")
    parts = [struct.pack("<BHH", MAGIC, version, len(event_types))]
    for event in event_types:
        parts.append(struct.pack("<H", event.event_id))
        parts.append(event.name.encode("ascii") + b"\0")
        parts.append(struct.pack("<H", len(event.variables)))
        for var in event.variables:
            if var.type_code not in TYPE_CODES:
                raise ValueError(f"variable {var.name}: unknown type code {var.type_code!r}")
            parts.append(f"{var.name}({var.type_code})".encode("ascii") + b"\0")
    return b"".join(parts)


def encode_records(event: UsdEventType, columns: Mapping[str, np.ndarray], version: int = 2) -> bytes:
    """Columns (``timestamp_us`` plus every variable) -> the packed records of one event type."""
    missing = [v.name for v in event.variables if v.name not in columns] + (
        [] if "timestamp_us" in columns else ["timestamp_us"]
    )
    if missing:
        raise ValueError(f"event {event.name!r}: missing columns {missing}")
    stamps = np.asarray(columns["timestamp_us"], dtype=np.int64)
    if version == 1:
        if np.any(stamps % 1000):
            raise ValueError("usdlog v1 stores milliseconds: timestamps must be whole milliseconds")
        stamps = stamps // 1000
    records = np.empty(len(stamps), dtype=event.record_dtype(version))
    records["_event_id"] = event.event_id
    records["_timestamp"] = stamps
    for var in event.variables:
        records[var.name] = columns[var.name]
    return records.tobytes()


class UsdLogWriter:
    """Streams a usdlog the way the firmware does: header at open, records as they come, CRC at close."""

    def __init__(self, path: str | Path, event_types: Sequence[UsdEventType], version: int = 2) -> None:
        self.path = Path(path)
        self.version = version
        self._types = {t.event_id: t for t in event_types}
        self._file = self.path.open("wb")
        self._crc = 0
        self._write(encode_header(event_types, version))

    def _write(self, chunk: bytes) -> None:
        self._crc = zlib.crc32(chunk, self._crc)
        self._file.write(chunk)

    def write(self, event_id: int, timestamp_us: int, values: Sequence[float | int]) -> None:
        event = self._types[event_id]
        columns = {"timestamp_us": [timestamp_us]}
        columns.update({v.name: [x] for v, x in zip(event.variables, values, strict=True)})
        self._write(encode_records(event, columns, self.version))

    def write_columns(self, event_id: int, columns: Mapping[str, np.ndarray]) -> None:
        self._write(encode_records(self._types[event_id], columns, self.version))

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.write(struct.pack("<I", self._crc))
            self._file.close()

    def __enter__(self) -> UsdLogWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def write_usdlog(
    path: str | Path,
    event_types: Sequence[UsdEventType],
    records: Mapping[str, Mapping[str, np.ndarray]] | Iterable[tuple[int, int, Sequence[float | int]]],
    version: int = 2,
) -> None:
    """Write a complete usdlog. ``records`` is either per event name a dict of columns (merged in timestamp
    order, ties in event-type order) or an iterable of ``(event_id, timestamp_us, values)`` in file order."""
    with UsdLogWriter(path, event_types, version) as writer:
        if isinstance(records, Mapping):
            by_name = {t.name: t for t in event_types}
            unknown = set(records) - set(by_name)
            if unknown:
                raise ValueError(f"records for undeclared event types {sorted(unknown)}")
            if len(records) == 1:
                ((name, columns),) = records.items()
                writer.write_columns(by_name[name].event_id, columns)
                return
            blobs, stamps = [], []
            for name, columns in records.items():
                event = by_name[name]
                size = event.record_size(version)
                blob = encode_records(event, columns, version)
                blobs += [blob[i : i + size] for i in range(0, len(blob), size)]
                stamps += list(np.asarray(columns["timestamp_us"], dtype=np.int64))
            for index in np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable"):
                writer._write(blobs[index])
        else:
            for event_id, timestamp_us, values in records:
                writer.write(event_id, timestamp_us, values)


def fixed_frequency_event(variables: Iterable[tuple[str, str]]) -> UsdEventType:
    """The synchronous event type from ``(group.name, struct code)`` pairs."""
    return UsdEventType(
        FIXED_FREQUENCY_ID, FIXED_FREQUENCY_NAME, tuple(UsdVariable(n, c) for n, c in variables)
    )
