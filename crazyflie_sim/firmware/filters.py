"""The firmware's second-order low-pass (``filter.c: lpf2p``), in float64 for the 1 kHz sensor path.

Butterworth biquad for sample rate ``fs`` and cutoff ``fc``::

    ohm = tan(pi fc / fs),  c = 1 + 2 cos(pi/4) ohm + ohm^2
    b0 = ohm^2 / c,  b1 = 2 b0,  b2 = b0
    a1 = 2 (ohm^2 - 1) / c,  a2 = (1 - 2 cos(pi/4) ohm + ohm^2) / c
    d0 = x - a1 d1 - a2 d2;  y = b0 d0 + b1 d1 + b2 d2;  d2 <- d1;  d1 <- d0
"""

from __future__ import annotations

import math


class Lpf2p:
    __slots__ = ("b0", "b1", "b2", "a1", "a2", "d1", "d2")

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        ohm = math.tan(math.pi * cutoff_hz / sample_hz)
        c = 1.0 + 2.0 * math.cos(math.pi / 4) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4) * ohm + ohm * ohm) / c
        self.d1 = 0.0
        self.d2 = 0.0

    def apply(self, x: float) -> float:
        d0 = x - self.d1 * self.a1 - self.d2 * self.a2
        if not math.isfinite(d0):
            d0 = x
        y = d0 * self.b0 + self.d1 * self.b1 + self.d2 * self.b2
        self.d2 = self.d1
        self.d1 = d0
        return y

    def reset(self) -> None:
        self.d1 = self.d2 = 0.0


class Lpf2p3:
    """Three ``Lpf2p`` with the same coefficients, applied in one call (the 1 kHz IMU path)."""

    __slots__ = ("b0", "b1", "b2", "a1", "a2", "state")

    def __init__(
        self, sample_hz: float, cutoff_hz: float, initial: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ):
        one = Lpf2p(sample_hz, cutoff_hz)
        self.b0, self.b1, self.b2, self.a1, self.a2 = one.b0, one.b1, one.b2, one.a1, one.a2
        steady = 1.0 / (1.0 + self.a1 + self.a2)  # delay value whose output is the input (DC gain 1)
        self.state = [v * steady for v in initial for _ in (0, 1)]  # x1, x2, y1, y2, z1, z2

    def apply(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        b0, b1, b2, a1, a2 = self.b0, self.b1, self.b2, self.a1, self.a2
        x1, x2, y1, y2, z1, z2 = self.state
        x0 = x - x1 * a1 - x2 * a2
        y0 = y - y1 * a1 - y2 * a2
        z0 = z - z1 * a1 - z2 * a2
        self.state = [x0, x1, y0, y1, z0, z1]
        return (
            x0 * b0 + x1 * b1 + x2 * b2,
            y0 * b0 + y1 * b1 + y2 * b2,
            z0 * b0 + z1 * b1 + z2 * b2,
        )
