"""The deck client: every USB command of docs/usb-protocol.md over the deck's USB serial port (a Teensy
CDC-ACM device, or the pty of ``deck_sim``).

Each call sends one request and waits for the response with the same seq; a lost response is retried
(every command is safe to repeat: a resent upload chunk is acknowledged when it matches). Errors reach the
user as ``DeckError`` naming the port and what went wrong.

    with DeckClient.open("/dev/ttyACM0") as deck:
        print(deck.identify())
        deck.upload(blob_bytes)          # chunks with per-chunk CRCs, whole-blob CRC, explicit commit
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.protocols import usb


class DeckError(UserFacingError):
    """The deck did not answer, or answered with an error; the message says which and what to do."""


@dataclass(frozen=True)
class CommitResult:
    slot: int
    generation: int
    blob_crc: int  # the blob's own CRC field (its last 4 bytes), as IDENTIFY reports it


class DeckClient:
    """Request/response over a byte stream with ``write(bytes)`` and ``read(n)`` (pyserial semantics:
    ``read`` returns what arrived within the port's timeout)."""

    def __init__(self, port, name: str = "deck", timeout_s: float = 1.0, retries: int = 2) -> None:
        self._port = port
        self._name = name
        self._timeout_s = timeout_s
        self._retries = retries
        self._seq = 0
        self._parser = usb.FrameParser(want_response=True)

    @classmethod
    def open(cls, path: str, timeout_s: float = 1.0) -> DeckClient:
        import serial

        try:
            port = serial.Serial(path, baudrate=115200, timeout=0.02)
        except (OSError, serial.SerialException) as exc:
            raise DeckError(f"cannot open the deck's USB serial port {path}: {exc}") from exc
        return cls(port, name=path, timeout_s=timeout_s)

    def close(self) -> None:
        self._port.close()

    def __enter__(self) -> DeckClient:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # ------------------------------------------------------------------------------------ transport

    def request(self, command: int, payload: bytes = b"", ok: tuple[int, ...] = (usb.ST_OK,)) -> usb.Frame:
        """Send one request, return its response; raises DeckError on silence or an unexpected status."""
        self._seq = (self._seq + 1) & 0xFF
        frame = usb.encode_frame(command, self._seq, payload)
        for _attempt in range(self._retries + 1):
            try:
                self._port.write(frame)
                response = self._await(command | usb.RESPONSE, self._seq)
            except OSError as exc:  # pyserial's errors are OSErrors: closed port, unplugged device, dead pty
                raise DeckError(
                    f"{self._name}: the USB link broke during command 0x{command:02X} ({exc}); "
                    "an upload cut before its commit leaves the previous weights active"
                ) from exc
            if response is not None:
                if response.status not in ok:
                    raise DeckError(
                        f"{self._name}: command 0x{command:02X} failed: "
                        f"{usb.STATUS_NAMES.get(response.status, response.status)}"
                    )
                return response
        raise DeckError(
            f"{self._name}: no answer to command 0x{command:02X} within {self._timeout_s:g} s "
            f"({self._retries + 1} tries): is the deck firmware running and the right port chosen?"
        )

    def _await(self, command: int, seq: int) -> usb.Frame | None:
        deadline = time.monotonic() + self._timeout_s
        while time.monotonic() < deadline:
            data = self._port.read(max(1, getattr(self._port, "in_waiting", 0)))
            frames = self._parser.feed(data) if data else self._parser.idle()
            for frame in frames:
                if frame.command == command and frame.seq == seq:
                    return frame
        return None

    # ------------------------------------------------------------------------------------- commands

    def identify(self) -> usb.Identity:
        response = self.request(usb.CMD_IDENTIFY)
        identity = usb.decode_identity(response.data)
        if identity.usb_version != usb.VERSION:
            raise DeckError(
                f"{self._name}: deck speaks USB protocol v{identity.usb_version}, we speak v{usb.VERSION}"
            )
        return identity

    def upload(
        self, blob: bytes, chunk_size: int = usb.MAX_DATA, progress: Callable[[int, int], None] | None = None
    ) -> CommitResult:
        """Write ``blob`` into the deck's inactive slot and commit it; the deck switches only after the
        whole-blob CRC and its own validation pass (a rejection names the blob check that failed)."""
        blob_crc = zlib.crc32(blob)
        self.request(usb.CMD_UPLOAD_BEGIN, usb.upload_begin_payload(len(blob), blob_crc))
        for offset in range(0, len(blob), chunk_size):
            self.request(
                usb.CMD_UPLOAD_CHUNK, usb.upload_chunk_payload(offset, blob[offset : offset + chunk_size])
            )
            if progress is not None:
                progress(min(offset + chunk_size, len(blob)), len(blob))
        response = self.request(
            usb.CMD_UPLOAD_COMMIT,
            blob_crc.to_bytes(4, "little"),
            ok=(usb.ST_OK, usb.ST_BLOB_REJECTED, usb.ST_BAD_STATE),
        )
        if response.status == usb.ST_BLOB_REJECTED:
            raise DeckError(
                f"{self._name}: the deck rejected the weights: {usb.blob_status_name(response.data[0])}; "
                "the previous weights stay active"
            )
        if response.status == usb.ST_BAD_STATE:
            # A retried commit whose first answer was lost finds the upload already committed.
            ident = self.identify()
            blob_field = int.from_bytes(blob[-4:], "little")
            if ident.active_slot != usb.SLOT_DEFAULT and (ident.blob_crc, ident.blob_size) == (
                blob_field,
                len(blob),
            ):
                return CommitResult(ident.active_slot, ident.generation, blob_field)
            raise DeckError(
                f"{self._name}: the deck refused to switch weights (it is flying an armed Crazyflie, or the "
                "upload was interrupted); land or select standby and upload again"
            )
        return CommitResult(
            response.data[1],
            int.from_bytes(response.data[2:6], "little"),
            int.from_bytes(blob[-4:], "little"),
        )

    def read_blob(self, slot: int = usb.SLOT_ACTIVE, chunk_size: int = usb.MAX_DATA) -> bytes:
        """The whole blob stored in ``slot`` (0, 1, SLOT_ACTIVE or SLOT_DEFAULT)."""
        first = self.request(usb.CMD_READ_BLOB, usb.read_blob_payload(slot, 0, 0))
        total = int.from_bytes(first.data[:4], "little")
        parts = []
        for offset in range(0, total, chunk_size):
            n = min(chunk_size, total - offset)
            parts.append(self.request(usb.CMD_READ_BLOB, usb.read_blob_payload(slot, offset, n)).data[4:])
        return b"".join(parts)

    def set_mode(self, mode: int) -> None:
        self.request(usb.CMD_SET_MODE, bytes([mode]))

    def stats(self) -> usb.Stats:
        return usb.decode_stats(self.request(usb.CMD_GET_STATS).data)

    def reset_stats(self) -> None:
        self.request(usb.CMD_RESET_STATS)

    def set_config(self, link_timeout_us: int, late_us: int, overrun_ns: int) -> None:
        self.request(usb.CMD_SET_CONFIG, usb.set_config_payload(link_timeout_us, late_us, overrun_ns))

    def log_start(self, decimation: int = 1) -> int:
        """Start (and clear) the flight log; returns its capacity in records."""
        return int.from_bytes(self.request(usb.CMD_LOG_START, bytes([decimation])).data[:4], "little")

    def log_stop(self) -> None:
        self.request(usb.CMD_LOG_STOP)

    def log_info(self) -> usb.LogInfo:
        return usb.decode_log_info(self.request(usb.CMD_LOG_INFO).data)

    def log_download(self) -> np.ndarray:
        """Every record still in the ring, as a structured array (``usb.LOG_RECORD_DTYPE``)."""
        info = self.log_info()
        chunks, index = [], info.first_index
        per_read = usb.MAX_DATA // usb.LOG_RECORD_LEN
        while index < info.next_index:
            payload = (index).to_bytes(4, "little") + min(per_read, info.next_index - index).to_bytes(
                2, "little"
            )
            data = self.request(usb.CMD_LOG_READ, payload).data
            got_index = int.from_bytes(data[:4], "little")
            count = int.from_bytes(data[4:6], "little")
            if count == 0:
                break
            chunks.append(data[6 : 6 + count * usb.LOG_RECORD_LEN])
            index = got_index + count
        return np.frombuffer(b"".join(chunks), dtype=np.dtype(usb.LOG_RECORD_DTYPE))

    def reboot_to_bootloader(self) -> None:
        self.request(usb.CMD_REBOOT_BOOTLOADER)
