"""The Crazyflie <-> SNN deck UART protocol, version 1: Python mirror of
``deck_firmware/protocol/cf_deck_uart.h`` (the one C definition; the document is docs/uart-protocol.md).

Frame = ``0xA5 | (version << 4) | type | seq | x | payload | crc16``::

    request (Crazyflie -> deck), 18 bytes: x = flags (bit 0 armed with thrust > 0),
        payload = i16 setpoint roll, pitch, yaw; i16 measured rate roll, pitch, yaw   [0.1 deg/s]
    reply (deck -> Crazyflie), 24 bytes: x = status bits (STATUS_*),
        payload = i16 roll P, I, D; pitch P, I, D; yaw P, I, D                        [rate-PID units]
    crc16 = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over hdr..payload, little-endian

Rates go on the wire as ``sat_i16(f32(v) * 10)`` and come off as ``f32(w) / 10``; terms as
``sat_i16(term)`` (round half to even, saturating, NaN -> 0), bit for bit as the C header does.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from neurocf_common.protocols.resync import drop_to_next_sync

SYNC = 0xA5
VERSION = 1
TYPE_REQUEST = 1
TYPE_REPLY = 2
REQUEST_LEN = 18
REPLY_LEN = 24
MAX_FRAME_LEN = 24
BAUD_DEFAULT = 460800
RATE_UNITS_PER_DPS = 10

FLAG_ARMED = 0x01

STATUS_RUNNING = 0x01
STATUS_RESET = 0x02
STATUS_DEFAULT_WTS = 0x04
STATUS_BYPASS = 0x08
STATUS_SATURATED = 0x10
STATUS_OVERRUN = 0x20
STATUS_NAMES = {
    STATUS_RUNNING: "running",
    STATUS_RESET: "reset",
    STATUS_DEFAULT_WTS: "default weights",
    STATUS_BYPASS: "bypass",
    STATUS_SATURATED: "saturated",
    STATUS_OVERRUN: "overrun",
}


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def sat_i16(values) -> np.ndarray:
    """f32 -> int16 exactly as ``cfdeck_sat_i16``: NaN -> 0, saturate, round half to even."""
    v = np.asarray(values, dtype=np.float32)
    out = np.rint(np.nan_to_num(v, nan=0.0, posinf=32767.0, neginf=-32768.0))
    return np.clip(out, -32768, 32767).astype(np.int16)


def rate_to_wire(deg_per_s) -> np.ndarray:
    """deg/s (f32) -> int16 0.1 deg/s: ``sat_i16(f32(v) * 10)``, the f32 product as in C."""
    return sat_i16(np.asarray(deg_per_s, dtype=np.float32) * np.float32(RATE_UNITS_PER_DPS))


def rate_from_wire(wire) -> np.ndarray:
    """int16 0.1 deg/s -> deg/s f32: ``f32(w) / 10`` (one f32 division, as the deck computes it)."""
    return np.asarray(wire, dtype=np.int16).astype(np.float32) / np.float32(RATE_UNITS_PER_DPS)


@dataclass(frozen=True)
class Request:
    seq: int
    flags: int
    setpoint: tuple[int, int, int]  # 0.1 deg/s
    measured: tuple[int, int, int]  # 0.1 deg/s (pitch = -gyro.y)

    @property
    def armed(self) -> bool:
        return bool(self.flags & FLAG_ARMED)


@dataclass(frozen=True)
class Reply:
    seq: int
    status: int
    terms: tuple[int, ...]  # roll P, I, D, pitch P, I, D, yaw P, I, D

    def status_names(self) -> list[str]:
        return [name for bit, name in STATUS_NAMES.items() if self.status & bit]


def _finish(body: bytes) -> bytes:
    return body + struct.pack("<H", crc16(body[1:]))


def encode_request(req: Request) -> bytes:
    return _finish(
        struct.pack(
            "<BBBB6h",
            SYNC,
            (VERSION << 4) | TYPE_REQUEST,
            req.seq & 0xFF,
            req.flags & 0xFF,
            *req.setpoint,
            *req.measured,
        )
    )


def encode_reply(rep: Reply) -> bytes:
    return _finish(
        struct.pack(
            "<BBBB9h", SYNC, (VERSION << 4) | TYPE_REPLY, rep.seq & 0xFF, rep.status & 0xFF, *rep.terms
        )
    )


def decode_request(frame: bytes) -> Request:
    """A complete, checked request frame (from FrameParser) -> Request."""
    values = struct.unpack_from("<6h", frame, 4)
    return Request(frame[2], frame[3], tuple(values[:3]), tuple(values[3:]))


def decode_reply(frame: bytes) -> Reply:
    return Reply(frame[2], frame[3], tuple(struct.unpack_from("<9h", frame, 4)))


def frame_len(frame_type: int) -> int:
    return REQUEST_LEN if frame_type == TYPE_REQUEST else REPLY_LEN


@dataclass
class FrameParser:
    """Streaming parser, byte-for-byte the C one: accepts frames of ``want_type`` only, resynchronises
    by rescanning its buffer for the next SYNC after any rejection; every byte fed ends up in
    ``bytes_in_frames`` or ``bytes_dropped`` or is still buffered (``pending``)."""

    want_type: int
    buf: bytearray = field(default_factory=bytearray)
    frames_ok: int = 0
    crc_errors: int = 0
    header_errors: int = 0
    bytes_dropped: int = 0
    bytes_in_frames: int = 0

    @property
    def pending(self) -> int:
        return len(self.buf)

    def _skip(self) -> None:
        self.bytes_dropped += drop_to_next_sync(self.buf, SYNC)

    def feed_byte(self, byte: int) -> bytes | None:
        if not self.buf and byte != SYNC:
            self.bytes_dropped += 1
            return None
        self.buf.append(byte)
        need = frame_len(self.want_type)
        while len(self.buf) >= 2:
            hdr = self.buf[1]
            if hdr >> 4 != VERSION or hdr & 0x0F != self.want_type:
                self.header_errors += 1
                self._skip()
                continue
            if len(self.buf) < need:
                return None
            crc = self.buf[need - 2] | (self.buf[need - 1] << 8)
            if crc16(bytes(self.buf[1 : need - 2])) != crc:
                self.crc_errors += 1
                self._skip()
                continue
            frame = bytes(self.buf[:need])
            self.buf.clear()
            self.frames_ok += 1
            self.bytes_in_frames += need
            return frame
        return None

    def feed(self, data: bytes) -> list[bytes]:
        """All frames completed by ``data``, in order."""
        return [f for f in (self.feed_byte(b) for b in data) if f is not None]
