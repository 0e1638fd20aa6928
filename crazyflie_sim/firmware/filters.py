"""The firmware's second-order low-pass (``filter.c: lpf2p``) on the 1 kHz sensor path.

The coefficients are the firmware's, designed once in float32 by ``training.pid.Lpf2pCoefficients``
(the Butterworth design and its equations are there); the simulator applies them in float64, which is
fast and, on the IMU path, closer to the firmware than anything its sensors can tell apart::

    d0 = x - a1 d1 - a2 d2;  y = b0 d0 + b1 d1 + b2 d2;  d2 <- d1;  d1 <- d0
"""

from __future__ import annotations

import math

from training.pid import Lpf2pCoefficients


class Lpf2p:
    __slots__ = ("b0", "b1", "b2", "a1", "a2", "d1", "d2")

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        c = Lpf2pCoefficients.design(sample_hz, cutoff_hz)
        self.b0, self.b1, self.b2, self.a1, self.a2 = c.b0, c.b1, c.b2, c.a1, c.a2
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
