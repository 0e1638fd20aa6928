"""The self-describing chunk of the dataset format: one header, one payload, each with its own CRC32.

Header (28 bytes, little-endian; see docs/dataset-format.md)::

    4s  magic           b"NCDK"
    u32 chunk index     0, 1, 2, ... in file order
    u16 kind            1 = samples, 2 = gap marker
    u16 n_channels      samples: the manifest's channel count; gap: 0
    u32 n_samples       samples: rows in this chunk; gap: 0
    u32 payload length  bytes
    u32 payload CRC32   zlib.crc32 of the payload
    u32 header CRC32    zlib.crc32 of the 24 bytes above

Samples payload: channel after channel (manifest order), each ``n_samples`` values little-endian.
Gap payload: UTF-8 JSON ``{"before_sample", "reason", "missing_samples", "t_from_us", "t_to_us"}``.
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import dataclass

import numpy as np

CHUNK_MAGIC = b"NCDK"
HEADER = struct.Struct("<4sIHHIII")
HEADER_SIZE = HEADER.size + 4
KIND_SAMPLES = 1
KIND_GAP = 2
MAX_GAP_PAYLOAD = 64 * 1024  # a gap marker is a short JSON object


@dataclass(frozen=True)
class Gap:
    """Samples that never arrived: recorded where they were missed, never bridged."""

    before_sample: int  # index of the first sample after the gap
    reason: str
    missing_samples: int | None = None
    t_from_us: int | None = None
    t_to_us: int | None = None

    def to_json(self) -> dict:
        return {
            "before_sample": self.before_sample,
            "reason": self.reason,
            "missing_samples": self.missing_samples,
            "t_from_us": self.t_from_us,
            "t_to_us": self.t_to_us,
        }


def encode_chunk(index: int, kind: int, n_channels: int, n_samples: int, payload: bytes) -> bytes:
    head = HEADER.pack(CHUNK_MAGIC, index, kind, n_channels, n_samples, len(payload), zlib.crc32(payload))
    return head + struct.pack("<I", zlib.crc32(head)) + payload


def encode_samples(index: int, columns: list[np.ndarray]) -> bytes:
    n_samples = len(columns[0])
    payload = b"".join(np.ascontiguousarray(c).tobytes() for c in columns)
    return encode_chunk(index, KIND_SAMPLES, len(columns), n_samples, payload)


def encode_gap(index: int, gap: Gap) -> bytes:
    payload = json.dumps(gap.to_json(), sort_keys=True).encode()
    return encode_chunk(index, KIND_GAP, 0, 0, payload)


@dataclass(frozen=True)
class RawChunk:
    index: int
    kind: int
    n_samples: int
    offset: int  # of the header in the file
    end: int  # offset just past the payload
    payload: memoryview


@dataclass(frozen=True)
class ChunkScan:
    """The whole chunks at the start of a file and, if scanning stopped early, why and where."""

    chunks: list[RawChunk]
    valid_end: int  # bytes from the start that hold whole, verified chunks
    problem: str | None  # None: the file is exactly a sequence of valid chunks


def chunk_at(
    view: memoryview, offset: int, dtypes: list[np.dtype], index: int | None = None
) -> tuple[RawChunk | None, str | None]:
    """The chunk whose header starts at ``offset``, verified (magic, both CRCs, ``index`` when given, the
    payload's size against the manifest) -> (chunk, None), or (None, what is wrong)."""
    row_bytes = sum(d.itemsize for d in dtypes)
    if offset + HEADER_SIZE > len(view):
        return None, f"partial header ({len(view) - offset} bytes)"
    head = bytes(view[offset : offset + HEADER.size])
    magic, found_index, kind, n_channels, n_samples, length, payload_crc = HEADER.unpack(head)
    (head_crc,) = struct.unpack_from("<I", view, offset + HEADER.size)
    if magic != CHUNK_MAGIC:
        return None, f"bad magic {magic!r}"
    if zlib.crc32(head) != head_crc:
        return None, "header CRC mismatch"
    if index is not None and found_index != index:
        return None, f"index {found_index}, expected {index}"
    if kind == KIND_GAP and length > MAX_GAP_PAYLOAD:
        return None, f"a gap marker of {length} bytes (at most {MAX_GAP_PAYLOAD})"
    start = offset + HEADER_SIZE
    if start + length > len(view):
        return None, f"partial payload ({len(view) - start} of {length} bytes)"
    payload = view[start : start + length]
    if zlib.crc32(payload) != payload_crc:
        return None, "payload CRC mismatch"
    if kind == KIND_SAMPLES and (n_channels != len(dtypes) or length != n_samples * row_bytes):
        return None, f"{n_channels} channels / {length} bytes do not fit the manifest"
    if kind not in (KIND_SAMPLES, KIND_GAP):
        return None, f"unknown kind {kind}"
    chunk = RawChunk(
        found_index, kind, n_samples if kind == KIND_SAMPLES else 0, offset, start + length, payload
    )
    if kind == KIND_GAP:
        try:
            decode_gap(chunk)
        except ValueError as exc:
            return None, f"gap marker does not decode ({exc})"
    return chunk, None


def scan_chunks(data: bytes | memoryview, dtypes: list[np.dtype]) -> ChunkScan:
    """Walk the chunks in order, verifying magic, index sequence, both CRCs and the payload size."""
    view = memoryview(data)
    chunks: list[RawChunk] = []
    offset = 0
    while offset < len(view):
        chunk, problem = chunk_at(view, offset, dtypes, len(chunks))
        if chunk is None:
            return ChunkScan(chunks, offset, f"chunk {len(chunks)} at byte {offset}: {problem}")
        chunks.append(chunk)
        offset = chunk.end
    return ChunkScan(chunks, offset, None)


@dataclass(frozen=True)
class TailSurvey:
    """What lies after the last whole chunk of a damaged or interrupted file."""

    torn_samples: int | None  # rows the first unreadable chunk's header announces (None: no valid header)
    whole_chunks: int  # intact chunks found further on (resynchronised on the magic): lost with the tail
    whole_samples: int  # their rows


def survey_tail(data: bytes | memoryview, start: int, dtypes: list[np.dtype]) -> TailSurvey:
    """Look past ``start`` (where scanning stopped) for intact chunks, so a repair can say what it drops:
    a recording killed mid-write leaves one torn chunk at the end and nothing after it."""
    view = memoryview(data)
    torn = None
    if start + HEADER_SIZE <= len(view):
        head = bytes(view[start : start + HEADER.size])
        magic, _, kind, _, n_samples, _, _ = HEADER.unpack(head)
        (head_crc,) = struct.unpack_from("<I", view, start + HEADER.size)
        if magic == CHUNK_MAGIC and zlib.crc32(head) == head_crc and kind == KIND_SAMPLES:
            torn = n_samples
    raw = bytes(view)
    whole = samples = 0
    position = raw.find(CHUNK_MAGIC, start + 1)
    while position >= 0:
        chunk, _ = chunk_at(view, position, dtypes)
        if chunk is None:
            position = raw.find(CHUNK_MAGIC, position + 1)
            continue
        whole += 1
        samples += chunk.n_samples
        position = raw.find(CHUNK_MAGIC, chunk.end)
    return TailSurvey(torn, whole, samples)


def decode_samples(chunk: RawChunk, dtypes: list[np.dtype]) -> list[np.ndarray]:
    columns, position = [], 0
    for dtype in dtypes:
        size = chunk.n_samples * dtype.itemsize
        columns.append(np.frombuffer(chunk.payload[position : position + size], dtype=dtype))
        position += size
    return columns


def _optional_int(fields: dict, key: str) -> int | None:
    value = fields.get(key)
    if value is not None and (not isinstance(value, int) or isinstance(value, bool)):
        raise ValueError(f"{key} is {value!r}, not an integer")
    return value


def decode_gap(chunk: RawChunk) -> Gap:
    """The gap marker's JSON; ValueError when it is not one (a chunk whose CRC matched but was forged)."""
    try:
        fields = json.loads(bytes(chunk.payload).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"not UTF-8 JSON: {exc}") from None
    if not isinstance(fields, dict):
        raise ValueError("not a JSON object")
    before, reason = fields.get("before_sample"), fields.get("reason")
    if not isinstance(before, int) or isinstance(before, bool) or before < 0 or not isinstance(reason, str):
        raise ValueError("before_sample must be a non-negative integer and reason a string")
    return Gap(
        before,
        reason,
        _optional_int(fields, "missing_samples"),
        _optional_int(fields, "t_from_us"),
        _optional_int(fields, "t_to_us"),
    )
