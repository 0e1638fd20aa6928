"""A stand-in Crazyflie for runner tests: virtual clock, high-level commander and 100 Hz telemetry.

The target follows the high-level commander's 7th-order smoothstep from where it was to each command's
goal over the command's duration; the position follows the target as a damped second-order system.
``sleep`` advances virtual time, so a 25 s sequence runs in a fraction of a second.
"""

from __future__ import annotations

import math

import numpy as np

from groundstation.crazyflie.events import Battery, LinkEvent
from groundstation.telemetry.session import MergedSample

DT = 0.01


def smoothstep7(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


class FakeCrazyflie:
    def __init__(self, omega: float = 6.0, damping: float = 0.6) -> None:
        self.t = 0.0
        self.target = np.zeros(3)
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.omega, self.damping = omega, damping
        self._from, self._to, self._start, self._duration = np.zeros(3), np.zeros(3), 0.0, 1.0
        self.calls: list[tuple] = []
        self.pending: list[MergedSample] = []
        self.events: list[object] = []
        self.tilt_deg = 0.0
        self.telemetry_on = True
        self.fail_on: str | None = None
        self.motors_on = True
        self._next_sample = 0.0

    # Clock
    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        end = self.t + max(seconds, 1e-4)
        while self.t < end - 1e-12:
            step = min(DT / 2, end - self.t)
            self._advance(step)

    def _advance(self, dt: float) -> None:
        self.t += dt
        s = (self.t - self._start) / self._duration
        self.target = self._from + (self._to - self._from) * smoothstep7(s)
        if self.motors_on:
            accel = (
                self.omega**2 * (self.target - self.position) - 2 * self.damping * self.omega * self.velocity
            )
            self.velocity += accel * dt
            self.position += self.velocity * dt
        while self.telemetry_on and self._next_sample <= self.t:
            values = {f"ctrltarget.{a}": float(v) for a, v in zip("xyz", self.target, strict=True)}
            values |= {f"stateEstimate.{a}": float(v) for a, v in zip("xyz", self.position, strict=True)}
            values |= {"stabilizer.roll": self.tilt_deg, "stabilizer.pitch": 0.0, "gyro.x": 0.0}
            self.pending.append(MergedSample(int(round(self._next_sample * 1000)) + 5000, values, {}))
            self._next_sample += DT

    # Commander
    def _command(self, name: str, goal, duration: float) -> None:
        self.calls.append((name, round(self.t, 3), tuple(goal), duration))
        if self.fail_on == name:
            raise RuntimeError(f"radio glitch during {name}")
        self._from, self._to = self.target.copy(), np.asarray(goal, dtype=float)
        self._start, self._duration = self.t, duration

    def takeoff(self, absolute_height_m: float, duration_s: float) -> None:
        self._command("takeoff", (self.target[0], self.target[1], absolute_height_m), duration_s)

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None:
        self._command("go_to", (x, y, z), duration_s)

    def land(self, absolute_height_m: float, duration_s: float) -> None:
        self._command("land", (self.target[0], self.target[1], absolute_height_m), duration_s)

    def stop(self) -> None:
        self.calls.append(("stop", round(self.t, 3), (), 0.0))
        self.motors_on = False

    # Telemetry
    def poll(self):
        samples, self.pending = self.pending, []
        events, self.events = self.events, []
        return samples, events

    def battery(self, volts: float) -> None:
        self.events.append(Battery("fake://0", volts))

    def lose_link(self) -> None:
        self.events.append(LinkEvent("lost", "fake://0", "Too many packets lost"))
        self.telemetry_on = False

    def kinds(self) -> list[str]:
        return [c[0] for c in self.calls]


def at_time(fake: FakeCrazyflie, when_s: float, action) -> None:
    """Run ``action(fake)`` once virtual time passes ``when_s`` (wraps sleep)."""
    original = fake.sleep
    state = {"done": False}

    def sleep(seconds: float) -> None:
        original(seconds)
        if not state["done"] and fake.t >= when_s:
            state["done"] = True
            action(fake)

    fake.sleep = sleep


def is_finite(values) -> bool:
    return all(math.isfinite(v) for v in values)
