"""CRTP packets as the firmware sees them: a one-byte header and up to 30 bytes of payload.

Header layout (crtp.h): ``header = (port & 0x0F) << 4 | (link bits) << 2 | (channel & 0x03)``. The two
link bits (2 and 3) belong to the radio link (cflib always sets them, the firmware's ``CRTP_HEADER``
leaves them clear); the responder ignores them on input and sends them clear, as the firmware does.
A *null packet* is one whose header has ``header & 0xF3 == 0xF3`` (port 15, channel 3): the radio's empty
poll. The firmware never hands it to a port.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_DATA_SIZE = 30
NULL_HEADER = 0xFF


class Port:
    """CRTP port numbers (crtp.h ``CRTPPort``)."""

    CONSOLE = 0x0
    PARAM = 0x2
    SETPOINT = 0x3
    MEM = 0x4
    LOG = 0x5
    LOCALIZATION = 0x6
    SETPOINT_GENERIC = 0x7
    SETPOINT_HL = 0x8
    SUPERVISOR = 0x9
    PLATFORM = 0xD
    LINK = 0xF


@dataclass(frozen=True)
class Packet:
    port: int
    channel: int
    data: bytes = b""

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 15 or not 0 <= self.channel <= 3:
            raise ValueError(f"CRTP port {self.port} / channel {self.channel} out of range")
        if len(self.data) > MAX_DATA_SIZE:
            raise ValueError(f"CRTP payload of {len(self.data)} bytes exceeds {MAX_DATA_SIZE}")

    @property
    def header(self) -> int:
        return (self.port << 4) | self.channel

    def to_bytes(self) -> bytes:
        """The packet as one UDP datagram (cflib's udpdriver: header byte, then the payload)."""
        return bytes((self.header,)) + self.data

    @staticmethod
    def from_bytes(raw: bytes) -> Packet:
        if not raw:
            raise ValueError("empty CRTP datagram (no header byte)")
        if len(raw) > MAX_DATA_SIZE + 1:
            raise ValueError(f"CRTP datagram of {len(raw)} bytes exceeds {MAX_DATA_SIZE + 1}")
        header = raw[0]
        return Packet((header >> 4) & 0x0F, header & 0x03, bytes(raw[1:]))


def is_null_header(header: int) -> bool:
    return (header & 0xF3) == 0xF3


def is_null(packet: Packet) -> bool:
    return is_null_header(packet.header)
