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


def scan_chunks(data: bytes | memoryview, dtypes: list[np.dtype]) -> ChunkScan:
    """Walk the chunks in order, verifying magic, index sequence, both CRCs and the payload size."""
    view = memoryview(data)
    row_bytes = sum(d.itemsize for d in dtypes)
    chunks: list[RawChunk] = []
    offset = 0
    while offset < len(view):
        where = f"chunk {len(chunks)} at byte {offset}"
        if offset + HEADER_SIZE > len(view):
            return ChunkScan(chunks, offset, f"{where}: partial header ({len(view) - offset} bytes)")
        head = bytes(view[offset : offset + HEADER.size])
        magic, index, kind, n_channels, n_samples, length, payload_crc = HEADER.unpack(head)
        (head_crc,) = struct.unpack_from("<I", view, offset + HEADER.size)
        if magic != CHUNK_MAGIC:
            return ChunkScan(chunks, offset, f"{where}: bad magic {magic!r}")
        if zlib.crc32(head) != head_crc:
            return ChunkScan(chunks, offset, f"{where}: header CRC mismatch")
        if index != len(chunks):
            return ChunkScan(chunks, offset, f"{where}: index {index}, expected {len(chunks)}")
        start = offset + HEADER_SIZE
        if start + length > len(view):
            return ChunkScan(
                chunks, offset, f"{where}: partial payload ({len(view) - start} of {length} bytes)"
            )
        payload = view[start : start + length]
        if zlib.crc32(payload) != payload_crc:
            return ChunkScan(chunks, offset, f"{where}: payload CRC mismatch")
        if kind == KIND_SAMPLES and (n_channels != len(dtypes) or length != n_samples * row_bytes):
            return ChunkScan(
                chunks, offset, f"{where}: {n_channels} channels / {length} bytes do not fit the manifest"
            )
        if kind not in (KIND_SAMPLES, KIND_GAP):
            return ChunkScan(chunks, offset, f"{where}: unknown kind {kind}")
        chunks.append(RawChunk(index, kind, n_samples, offset, start + length, payload))
        offset = start + length
    return ChunkScan(chunks, offset, None)


def decode_samples(chunk: RawChunk, dtypes: list[np.dtype]) -> list[np.ndarray]:
    columns, position = [], 0
    for dtype in dtypes:
        size = chunk.n_samples * dtype.itemsize
        columns.append(np.frombuffer(chunk.payload[position : position + size], dtype=dtype))
        position += size
    return columns


def decode_gap(chunk: RawChunk) -> Gap:
    fields = json.loads(bytes(chunk.payload).decode())
    return Gap(
        int(fields["before_sample"]),
        str(fields["reason"]),
        fields.get("missing_samples"),
        fields.get("t_from_us"),
        fields.get("t_to_us"),
    )
