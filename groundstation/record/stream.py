"""The firmware patch's 500 Hz app-channel stream (docs/appchannel-stream.md) as dataset rows.

Sample ``k`` of the stream is rate-loop period ``k`` since the Crazyflie booted (the packet's index,
unwrapped by ``StreamReceiver``), so ``timestamp_us = k · 2000``. The values are the wire's: a rate
``w`` (int16, 0.1 deg/s) is stored as ``f32(w) / 10`` deg/s, the same single f32 division the deck does
(``uart.rate_from_wire``), so ``rate_to_wire`` of a stored value gives ``w`` back. The stream carries the
rate loop's measured pitch, −gyro.y; the dataset stores ``gyro.y`` as logged (its negation, exact).
Samples lost between packets (index jumps) become dataset gap markers holding the count and the missing
stretch of time; packets that are not stream packets are counted and skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neurocf_common.protocols import appstream, uart
from training.data.dataset import TIME_CHANNEL, DatasetWriter

PERIOD_US = 2000
RATE_HZ = 1e6 / PERIOD_US
SETPOINT_CHANNELS = ("controller.rollRate", "controller.pitchRate", "controller.yawRate")
GYRO_CHANNELS = ("gyro.x", "gyro.y", "gyro.z")


def stream_channels() -> list[dict]:
    channels = [{"name": TIME_CHANNEL, "dtype": "int64", "unit": "us"}]
    channels += [{"name": n, "dtype": "float32", "unit": "deg/s"} for n in SETPOINT_CHANNELS + GYRO_CHANNELS]
    channels += [
        {"name": "armed", "dtype": "uint8", "unit": ""},
        {"name": "snn_axes", "dtype": "uint8", "unit": ""},
    ]
    return channels


def sample_columns(samples: list[appstream.StreamSample]) -> dict[str, np.ndarray]:
    """Dataset columns of consecutive stream samples (see the module docstring)."""
    setpoint = uart.rate_from_wire(np.array([s.setpoint_raw for s in samples], dtype=np.int16).reshape(-1, 3))
    measured = uart.rate_from_wire(np.array([s.measured_raw for s in samples], dtype=np.int16).reshape(-1, 3))
    columns = {TIME_CHANNEL: np.array([s.index * PERIOD_US for s in samples], dtype=np.int64)}
    for k, name in enumerate(SETPOINT_CHANNELS):
        columns[name] = setpoint[:, k]
    columns["gyro.x"], columns["gyro.y"], columns["gyro.z"] = measured[:, 0], -measured[:, 1], measured[:, 2]
    columns["armed"] = np.array([s.armed for s in samples], dtype=np.uint8)
    columns["snn_axes"] = np.array([s.snn_axes for s in samples], dtype=np.uint8)
    return columns


@dataclass
class StreamToDataset:
    """Feeds app-channel payloads into a ``DatasetWriter``; counts what arrived, was lost or was bad."""

    writer: DatasetWriter
    receiver: appstream.StreamReceiver
    next_index: int | None = None  # the unwrapped index expected next (None before the first sample)

    @classmethod
    def new(cls, writer: DatasetWriter) -> StreamToDataset:
        return cls(writer, appstream.StreamReceiver())

    def feed(self, payload: bytes) -> int:
        """One packet; returns the rows appended."""
        lost_before = self.receiver.lost_samples
        samples = self.receiver.feed(bytes(payload))
        if not samples:
            return 0
        lost = self.receiver.lost_samples - lost_before
        if lost:
            self.writer.mark_gap(
                "app-channel stream index jump",
                missing_samples=lost,
                t_from_us=self.next_index * PERIOD_US if self.next_index is not None else None,
                t_to_us=samples[0].index * PERIOD_US,
            )
        self.writer.append(sample_columns(samples))
        self.next_index = samples[-1].index + 1
        return len(samples)
