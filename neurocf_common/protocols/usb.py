"""The ground station <-> SNN deck USB-serial protocol, version 1: Python mirror of
``deck_firmware/protocol/deck_usb.h`` (the one C definition; the document is docs/usb-protocol.md).

Frame = ``0xD5 0x7E | version | command | seq | len u16 | payload | crc32 u32`` (little-endian; the CRC is
zlib's CRC-32 of version..payload). Requests use commands 0x01..0x7F; a response carries the request's
command | 0x80 and its seq, and its payload starts with a status byte (``ST_*``).
This module holds the framing, the streaming parser and the payload layouts of every command; the
client that drives a deck with them is ``neurocf_common.protocols.usb_client``.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

from neurocf_common.protocols.resync import drop_to_next_sync

SYNC0 = 0xD5
SYNC1 = 0x7E
VERSION = 2
HEADER_LEN = 7
OVERHEAD = 11
MAX_PAYLOAD = 1024
MAX_FRAME = OVERHEAD + MAX_PAYLOAD
MAX_DATA = 1008
RESPONSE = 0x80
LOG_RECORD_LEN = 32

CMD_IDENTIFY = 0x01
CMD_UPLOAD_BEGIN = 0x02
CMD_UPLOAD_CHUNK = 0x03
CMD_UPLOAD_COMMIT = 0x04
CMD_UPLOAD_ABORT = 0x05
CMD_READ_BLOB = 0x06
CMD_SET_MODE = 0x07
CMD_GET_STATS = 0x08
CMD_RESET_STATS = 0x09
CMD_LOG_START = 0x0A
CMD_LOG_STOP = 0x0B
CMD_LOG_INFO = 0x0C
CMD_LOG_READ = 0x0D
CMD_REBOOT_BOOTLOADER = 0x0E
CMD_SET_CONFIG = 0x0F

ST_OK = 0
STATUS_NAMES = {
    0: "ok",
    1: "unknown command",
    2: "bad length",
    3: "bad state",
    4: "bad crc",
    5: "bad offset",
    6: "blob rejected",
    7: "flash error",
    8: "bad argument",
}
ST_UNKNOWN_COMMAND, ST_BAD_LENGTH, ST_BAD_STATE, ST_BAD_CRC, ST_BAD_OFFSET = 1, 2, 3, 4, 5
ST_BLOB_REJECTED, ST_FLASH_ERROR, ST_BAD_ARGUMENT = 6, 7, 8

# core/blob.h BlobStatus: why the deck rejected a blob.
BLOB_STATUS_NAMES = (
    "ok", "too short", "bad magic", "bad version", "bad header size", "size mismatch", "bad crc",
    "layout mismatch", "bad rng kind", "bad axis mask", "bad param set count", "bad axis param set",
    "bad input kind", "bad units", "reserved non-zero", "not finite", "bad decay", "bad counter bound",
    "wrong shape", "bad iwta mask",
)  # fmt: skip

MODE_RUN, MODE_BYPASS, MODE_STANDBY = 0, 1, 2
MODE_NAMES = {MODE_RUN: "run", MODE_BYPASS: "bypass", MODE_STANDBY: "standby"}
SLOT_STORED = 0x00
SLOT_ACTIVE = 0xFE
SLOT_DEFAULT = 0xFF

# IDENTIFY's weights source: where the running weights come from, and why the built-in ones run.
WEIGHTS_UPLOADED, WEIGHTS_NONE_STORED, WEIGHTS_STORED_BAD, WEIGHTS_NO_FILE_SYSTEM = 0, 1, 2, 3
STORED_BAD_HEADER = 0xFF  # weights detail for WEIGHTS_STORED_BAD: the stored file's own header or length


def weights_source_text(source: int, detail: int) -> str:
    """One line for ``deck status``: which weights run and why."""
    if source == WEIGHTS_UPLOADED:
        return "uploaded weights (stored on the deck)"
    if source == WEIGHTS_NONE_STORED:
        return (
            "built-in weights: none stored (never uploaded, or wiped when the deck firmware was last "
            "flashed); upload with 'groundstation deck upload'"
        )
    if source == WEIGHTS_STORED_BAD:
        why = "its header or length"
        if detail != STORED_BAD_HEADER:
            why = f"blob check '{blob_status_name(detail)}'"
        return f"built-in weights: the stored weights fail {why}; upload them again"
    if source == WEIGHTS_NO_FILE_SYSTEM:
        return "built-in weights: the deck's file system is not available (it could not be mounted)"
    return f"built-in weights (reason code {source})"


def blob_status_name(code: int) -> str:
    return BLOB_STATUS_NAMES[code] if 0 <= code < len(BLOB_STATUS_NAMES) else f"unknown ({code})"


def encode_frame(command: int, seq: int, payload: bytes = b"") -> bytes:
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"USB payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = struct.pack("<BBBH", VERSION, command & 0xFF, seq & 0xFF, len(payload)) + payload
    return bytes([SYNC0, SYNC1]) + body + struct.pack("<I", zlib.crc32(body))


@dataclass(frozen=True)
class Frame:
    command: int
    seq: int
    payload: bytes

    @property
    def status(self) -> int:
        """A response's status byte."""
        return self.payload[0] if self.payload else -1

    @property
    def data(self) -> bytes:
        return self.payload[1:]


@dataclass
class FrameParser:
    """Streaming parser mirroring ``deckusb_parser_*``: ``want_response`` True on the host. After a
    rejection it rescans its buffer for the next SYNC0; ``idle()`` abandons a partial frame (a corrupted
    length field waiting for bytes that never come) when the line has gone quiet."""

    want_response: bool
    buf: bytearray = field(default_factory=bytearray)
    frames_ok: int = 0
    crc_errors: int = 0
    header_errors: int = 0
    stalls: int = 0
    bytes_dropped: int = 0
    bytes_in_frames: int = 0

    @property
    def pending(self) -> int:
        return len(self.buf)

    def _skip(self) -> None:
        self.bytes_dropped += drop_to_next_sync(self.buf, SYNC0)

    def _scan(self) -> Frame | None:
        buf = self.buf
        while buf:
            if buf[0] != SYNC0:
                self._skip()
                continue
            if len(buf) < 2:
                return None
            ok = buf[1] == SYNC1
            if ok and len(buf) >= 3:
                ok = buf[2] == VERSION
            if ok and len(buf) >= 4:
                ok = bool(buf[3] & RESPONSE) == self.want_response
            plen = buf[5] | (buf[6] << 8) if len(buf) >= HEADER_LEN else 0
            if ok and plen > MAX_PAYLOAD:
                ok = False
            if not ok:
                self.header_errors += 1
                self._skip()
                continue
            if len(buf) < HEADER_LEN or len(buf) < OVERHEAD + plen:
                return None
            need = OVERHEAD + plen
            (crc,) = struct.unpack_from("<I", buf, HEADER_LEN + plen)
            if zlib.crc32(bytes(buf[2 : HEADER_LEN + plen])) != crc:
                self.crc_errors += 1
                self._skip()
                continue
            frame = Frame(buf[3], buf[4], bytes(buf[HEADER_LEN : HEADER_LEN + plen]))
            del buf[:need]
            self.frames_ok += 1
            self.bytes_in_frames += need
            return frame
        return None

    def feed(self, data: bytes) -> list[Frame]:
        frames = []
        for byte in data:
            if not self.buf and byte != SYNC0:
                self.bytes_dropped += 1
                continue
            self.buf.append(byte)
            frame = self._scan()
            if frame is not None:
                frames.append(frame)
        return frames

    def idle(self) -> list[Frame]:
        """The line went quiet: unless a complete frame is buffered, abandon the partial frame at the
        front (one skip to the next SYNC0, as ``deckusb_parser_idle``); return the complete frames that
        follow. Call again while ``pending`` and the line stays quiet."""
        frame = self._scan()
        if frame is None and self.buf:
            self.stalls += 1
            self._skip()
            frame = self._scan()
        frames = []
        while frame is not None:
            frames.append(frame)
            frame = self._scan()
        return frames


# ------------------------------------------------------------------------------------------- payloads


@dataclass(frozen=True)
class Identity:
    firmware: tuple[int, int]
    usb_version: int
    uart_version: int
    n_units: tuple[int, int, int]
    max_blob_size: int
    active_slot: int  # SLOT_STORED or SLOT_DEFAULT
    mode: int
    generation: int
    blob_size: int
    blob_crc: int
    model_id: bytes
    rng_kind: int
    axis_mask: int
    flags: int
    weights_source: int  # WEIGHTS_*
    weights_detail: int  # for WEIGHTS_STORED_BAD: a blob status or STORED_BAD_HEADER

    @property
    def weights_text(self) -> str:
        return weights_source_text(self.weights_source, self.weights_detail)

    @property
    def default_weights(self) -> bool:
        return bool(self.flags & 1)

    @property
    def link_up(self) -> bool:
        return bool(self.flags & 2)

    @property
    def logging(self) -> bool:
        return bool(self.flags & 4)

    @property
    def uploading(self) -> bool:
        return bool(self.flags & 8)


IDENTITY_FORMAT = "<BBBB3HIBBIII16sBBBBB"  # 49 bytes


def decode_identity(data: bytes) -> Identity:
    v = struct.unpack(IDENTITY_FORMAT, data[: struct.calcsize(IDENTITY_FORMAT)])
    return Identity((v[0], v[1]), v[2], v[3], tuple(v[4:7]), *v[7:])


def encode_identity(ident: Identity) -> bytes:
    return struct.pack(
        IDENTITY_FORMAT, *ident.firmware, ident.usb_version, ident.uart_version, *ident.n_units,
        ident.max_blob_size, ident.active_slot, ident.mode, ident.generation, ident.blob_size,
        ident.blob_crc, ident.model_id, ident.rng_kind, ident.axis_mask, ident.flags, ident.weights_source,
        ident.weights_detail,
    )  # fmt: skip


STATS_FIELDS = (
    "frames_good", "frames_bad", "bytes_dropped", "frames_late", "timeouts", "resets", "steps",
    "overruns", "loop_min_ns", "loop_mean_ns", "loop_max_ns", "usb_frames_good", "usb_frames_bad",
    "uptime_ms", "rng_step",
)  # fmt: skip


@dataclass(frozen=True)
class Stats:
    frames_good: int
    frames_bad: int
    bytes_dropped: int
    frames_late: int
    timeouts: int
    resets: int
    steps: int
    overruns: int
    loop_min_ns: int
    loop_mean_ns: int
    loop_max_ns: int
    usb_frames_good: int
    usb_frames_bad: int
    uptime_ms: int
    rng_step: int


def decode_stats(data: bytes) -> Stats:
    return Stats(*struct.unpack("<15I", data[:60]))


@dataclass(frozen=True)
class LogInfo:
    running: bool
    decimation: int
    record_len: int
    capacity: int
    first_index: int
    next_index: int


def decode_log_info(data: bytes) -> LogInfo:
    running, decimation, record_len, capacity, first, nxt = struct.unpack("<BBHIII", data[:16])
    return LogInfo(bool(running), decimation, record_len, capacity, first, nxt)


LOG_RECORD_DTYPE = [
    ("t_us", "<u4"),
    ("loop_us", "<u2"),
    ("seq", "u1"),
    ("status", "u1"),
    ("setpoint", "<i2", (3,)),
    ("measured", "<i2", (3,)),
    ("command", "<i2", (3,)),
    ("spikes", "<u2", (3,)),
]


def upload_begin_payload(total_size: int, blob_crc: int) -> bytes:
    return struct.pack("<II", total_size, blob_crc)


def upload_chunk_payload(offset: int, data: bytes) -> bytes:
    if not 0 < len(data) <= MAX_DATA:
        raise ValueError(f"a chunk holds 1..{MAX_DATA} bytes, not {len(data)}")
    return struct.pack("<II", offset, zlib.crc32(data)) + data


def read_blob_payload(slot: int, offset: int, length: int) -> bytes:
    return struct.pack("<BIH", slot, offset, length)


def set_config_payload(link_timeout_us: int, late_us: int, overrun_ns: int) -> bytes:
    return struct.pack("<III", link_timeout_us, late_us, overrun_ns)
