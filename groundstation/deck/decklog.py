"""The deck's flight log on the ground: downloading it over USB into a ``.decklog`` file, reading that
file back, and turning it into CSV (layout in docs/deck-client.md).

A ``.decklog`` file is the deck's records unchanged behind a 32-byte header, so nothing is lost and the
CSV (or anything later) is derived from it::

    0   8s   magic b"NCDECKLG"
    8   u16  file version (1)
    10  u16  record length (32, docs/usb-protocol.md "Flight log records")
    12  u32  global index of the first record
    16  u32  number of records
    20  u32  records the deck had already overwritten before the download reached them (lost)
    24  u8   decimation the log ran with
    25  7s   zero
    32  records

Record time is the deck's microsecond clock (u32; it wraps after 71.6 min and is unwrapped on reading:
each step back adds 2^32). Rates are wire units (0.1 deg/s) and the measured pitch is the rate loop's,
i.e. −gyro.y; the CSV gives deg/s and says so in its column names.
"""

from __future__ import annotations

import csv
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.protocols import usb

MAGIC = b"NCDECKLG"
FILE_VERSION = 1
_HEADER = struct.Struct("<8sHHIIIB7x")
RECORD_DTYPE = np.dtype(usb.LOG_RECORD_DTYPE)
CSV_COLUMNS = (
    "index", "t_us", "loop_us", "seq", "status",
    "setpoint_roll_dps", "setpoint_pitch_dps", "setpoint_yaw_dps",
    "measured_roll_dps", "measured_pitch_dps", "measured_yaw_dps",
    "command_roll", "command_pitch", "command_yaw",
    "spikes_p", "spikes_i", "spikes_d",
)  # fmt: skip


@dataclass(frozen=True)
class DeckLog:
    first_index: int
    lost: int
    decimation: int
    records: np.ndarray  # RECORD_DTYPE

    def time_us(self) -> np.ndarray:
        """Deck time unwrapped to int64 µs."""
        t = self.records["t_us"].astype(np.int64)
        wraps = np.concatenate([[0], np.cumsum(np.diff(t) < 0)])
        return t + wraps * (1 << 32)


def download(deck, progress=None) -> DeckLog:
    """Every record the deck's ring still holds; records overwritten while downloading count as lost."""
    info = deck.log_info()
    if info.record_len != usb.LOG_RECORD_LEN:
        raise UserFacingError(
            f"the deck's log records are {info.record_len} bytes, this ground station reads "
            f"{usb.LOG_RECORD_LEN}: update the ground station or the deck firmware"
        )
    parts, index, first, lost = [], info.first_index, None, 0
    per_read = usb.MAX_DATA // usb.LOG_RECORD_LEN
    while index < info.next_index:
        count = min(per_read, info.next_index - index)
        data = deck.request(usb.CMD_LOG_READ, struct.pack("<IH", index, count)).data
        got_index, got = struct.unpack_from("<IH", data, 0)
        if got == 0:
            break
        if got_index > index:  # the ring overwrote these before we asked
            lost += got_index - index
        first = got_index if first is None else first
        parts.append(data[6 : 6 + got * usb.LOG_RECORD_LEN])
        index = got_index + got
        if progress is not None:
            progress(index - info.first_index, info.next_index - info.first_index)
    records = np.frombuffer(b"".join(parts), dtype=RECORD_DTYPE).copy()
    return DeckLog(info.first_index if first is None else first, lost, info.decimation, records)


def write_decklog(log: DeckLog, path: Path) -> None:
    header = _HEADER.pack(MAGIC, FILE_VERSION, usb.LOG_RECORD_LEN, log.first_index, len(log.records),
                          log.lost, log.decimation)  # fmt: skip
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        tmp.write_bytes(header + log.records.astype(RECORD_DTYPE).tobytes())
        tmp.replace(path)
    except OSError as exc:
        raise UserFacingError(f"cannot write {path}: {exc.strerror}") from exc


def read_decklog(path: Path) -> DeckLog:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise UserFacingError(f"cannot read {path}: {exc.strerror}") from exc
    if len(data) < _HEADER.size or data[:8] != MAGIC:
        raise UserFacingError(f"{path}: not a deck log (.decklog): the file does not start with {MAGIC!r}")
    _, version, record_len, first, count, lost, decimation = _HEADER.unpack_from(data, 0)
    if version != FILE_VERSION or record_len != usb.LOG_RECORD_LEN:
        raise UserFacingError(
            f"{path}: deck log version {version} with {record_len}-byte records; this reader knows version "
            f"{FILE_VERSION} with {usb.LOG_RECORD_LEN}-byte records"
        )
    body = data[_HEADER.size :]
    if len(body) != count * record_len:
        raise UserFacingError(
            f"{path}: truncated deck log: the header announces {count} records ({count * record_len} bytes), "
            f"the file holds {len(body)} bytes after the header"
        )
    return DeckLog(first, lost, decimation, np.frombuffer(body, dtype=RECORD_DTYPE).copy())


def write_csv(log: DeckLog, path: Path) -> int:
    """One CSV row per record (CSV_COLUMNS); rates in deg/s exactly as wire value / 10."""
    r = log.records
    t = log.time_us()
    try:
        with Path(path).open("w", newline="") as out:
            writer = csv.writer(out)
            writer.writerow(CSV_COLUMNS)
            for k in range(len(r)):
                writer.writerow(
                    [
                        log.first_index + k,
                        int(t[k]),
                        int(r["loop_us"][k]),
                        int(r["seq"][k]),
                        int(r["status"][k]),
                    ]
                    + [f"{v / 10:.1f}" for v in r["setpoint"][k].tolist()]
                    + [f"{v / 10:.1f}" for v in r["measured"][k].tolist()]
                    + r["command"][k].tolist()
                    + r["spikes"][k].tolist()
                )
    except OSError as exc:
        raise UserFacingError(f"cannot write {path}: {exc.strerror}") from exc
    return len(r)
