"""The training-data stream on the CRTP app channel (port 13, channel 2), version 1.

Python mirror of ``cf_firmware_patch/src/snn_stream.h`` (the one C definition; the document is
docs/appchannel-stream.md). The patched Crazyflie sends, when ``snn_ctl.stream`` = 1, one 29-byte packet
per two 500 Hz rate-loop periods::

    byte 0     (version << 4) | samples per packet (2)
    bytes 1-2  u16 LE index of the first sample (rate-loop periods since boot, mod 65536)
    13 bytes per sample: u8 flags (bit 0 armed, bits 1-3 SNN drove roll/pitch/yaw),
               3 x i16 LE rate setpoint roll/pitch/yaw, 3 x i16 LE measured rate (pitch = -gyro.y),
               all in 0.1 deg/s

cflib delivers the packets through ``cf.appchannel.packet_received``; feed their payloads to
``StreamReceiver.feed`` to get samples with an unwrapped index and a count of lost samples.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

PORT = 13
CHANNEL = 2
VERSION = 1
SAMPLES_PER_PACKET = 2
HEADER_LEN = 3
SAMPLE_LEN = 13
PACKET_LEN = HEADER_LEN + SAMPLES_PER_PACKET * SAMPLE_LEN  # 29 <= APPCHANNEL_MTU (30)
UNITS_PER_DPS = 10  # CFDECK_RATE_UNITS_PER_DPS

FLAG_ARMED = 0x01
_SAMPLE = struct.Struct("<B3h3h")
_HEADER = struct.Struct("<BH")


class AppStreamError(ValueError):
    """A packet that is not a version-1 stream packet."""


@dataclass(frozen=True)
class StreamSample:
    """One rate-loop period as the stock rate PID saw it."""

    index: int  # unwrapped by StreamReceiver; the raw u16 from decode_packet
    armed: bool
    snn_axes: int  # bit 0 roll, bit 1 pitch, bit 2 yaw: the axes the SNN drove
    setpoint_raw: tuple[int, int, int]  # 0.1 deg/s
    measured_raw: tuple[int, int, int]  # 0.1 deg/s, pitch = -gyro.y

    @property
    def setpoint_dps(self) -> tuple[float, float, float]:
        return tuple(v / UNITS_PER_DPS for v in self.setpoint_raw)  # type: ignore[return-value]

    @property
    def measured_dps(self) -> tuple[float, float, float]:
        return tuple(v / UNITS_PER_DPS for v in self.measured_raw)  # type: ignore[return-value]


def rate_to_wire(deg_per_s: float) -> int:
    """cfdeck_rate_to_wire: float32 product, round half to even, saturate to int16, NaN -> 0."""
    v = np.float32(deg_per_s) * np.float32(UNITS_PER_DPS)
    if np.isnan(v):
        return 0
    if v >= 32767.0:
        return 32767
    if v <= -32768.0:
        return -32768
    return int(np.rint(v))


def flags_of(armed: bool, snn_axes: int) -> int:
    return (FLAG_ARMED if armed else 0) | ((snn_axes & 0x07) << 1)


def decode_packet(payload: bytes) -> list[StreamSample]:
    """The samples of one packet, with their raw u16 indices; AppStreamError if it is not one."""
    if len(payload) != PACKET_LEN:
        raise AppStreamError(f"app-channel stream packet: {len(payload)} bytes, expected {PACKET_LEN}")
    header, first_index = _HEADER.unpack_from(payload, 0)
    version, count = header >> 4, header & 0x0F
    if version != VERSION:
        raise AppStreamError(f"app-channel stream packet: version {version}, this decoder reads {VERSION}")
    if count != SAMPLES_PER_PACKET:
        raise AppStreamError(f"app-channel stream packet: {count} samples, expected {SAMPLES_PER_PACKET}")
    samples = []
    for k in range(count):
        flags, *values = _SAMPLE.unpack_from(payload, HEADER_LEN + k * SAMPLE_LEN)
        samples.append(
            StreamSample(
                index=(first_index + k) & 0xFFFF,
                armed=bool(flags & FLAG_ARMED),
                snn_axes=(flags >> 1) & 0x07,
                setpoint_raw=tuple(values[:3]),  # type: ignore[arg-type]
                measured_raw=tuple(values[3:]),  # type: ignore[arg-type]
            )
        )
    return samples


def encode_packet(first_index: int, samples: Sequence[StreamSample]) -> bytes:
    """The packet the firmware sends for these samples (used by the simulated Crazyflie)."""
    if len(samples) != SAMPLES_PER_PACKET:
        raise ValueError(f"a packet holds {SAMPLES_PER_PACKET} samples, got {len(samples)}")
    out = bytearray(_HEADER.pack((VERSION << 4) | SAMPLES_PER_PACKET, first_index & 0xFFFF))
    for s in samples:
        out += _SAMPLE.pack(flags_of(s.armed, s.snn_axes), *s.setpoint_raw, *s.measured_raw)
    return bytes(out)


def make_sample(
    index: int, setpoint_dps: Sequence[float], measured_dps: Sequence[float], armed: bool, snn_axes: int
) -> StreamSample:
    """snn_stream_make_sample: quantise the rate PID's inputs exactly as the firmware does."""
    return StreamSample(
        index=index,
        armed=bool(armed),
        snn_axes=snn_axes & 0x07,
        setpoint_raw=tuple(rate_to_wire(v) for v in setpoint_dps),  # type: ignore[arg-type]
        measured_raw=tuple(rate_to_wire(v) for v in measured_dps),  # type: ignore[arg-type]
    )


class StreamReceiver:
    """Unwraps the 16-bit sample index and counts what was lost.

    lost_samples: samples missing between received ones (index gaps); bad_packets: payloads that were
    not stream packets (kept out of the samples, counted, never raised).
    """

    def __init__(self) -> None:
        self.samples_received = 0
        self.lost_samples = 0
        self.bad_packets = 0
        self._next: int | None = None  # unwrapped index expected next

    def feed(self, payload: bytes) -> list[StreamSample]:
        try:
            raw = decode_packet(payload)
        except AppStreamError:
            self.bad_packets += 1
            return []
        first = raw[0].index
        if self._next is None:
            unwrapped = first
        else:
            gap = (first - self._next) & 0xFFFF
            if gap >= 0x8000:  # an old or repeated packet: drop it rather than go back in time
                self.bad_packets += 1
                return []
            self.lost_samples += gap
            unwrapped = self._next + gap
        out = [
            StreamSample(unwrapped + k, s.armed, s.snn_axes, s.setpoint_raw, s.measured_raw)
            for k, s in enumerate(raw)
        ]
        self._next = unwrapped + len(raw)
        self.samples_received += len(out)
        return out
