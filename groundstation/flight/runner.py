"""Flying a sequence over the high-level commander, with an injectable clock, safety and an abort.

The runner sees the Crazyflie through three small interfaces, so a headless simulator (or a test) can
drive it faster than real time: a ``Clock`` (``now``, ``sleep``), a ``Commander`` (cflib's
``HighLevelCommander`` calls: takeoff, go_to, land, stop) and a ``Telemetry`` (``poll()`` -> merged log
samples and other events since the last poll). Every ``poll_s`` of clock time it polls, records the
samples, builds a ``FlightState`` and asks ``safety.check``. On a violation or an operator abort it
lands from where it is (``land`` over ``max(z / LAND_SPEED, 1 s)``) or stops, and marks the run failed
with the reason; a second abort during that landing stops at once. A take-off after which (and after
the holds that follow it) the position has not risen by half the height fails the run too (cflib gets
no reply to high-level commands, so a refused take-off is seen only this way). Any exception inside a
run does the same, and so does a KeyboardInterrupt where no signal handler turned Ctrl-C into
``abort()`` (a second one stops), so a failed run is always kept.

Time: commands are stamped with clock time since the run began. Samples carry the firmware's
unwrapped millisecond stamp ``s``; they are put on the same axis with the smallest observed offset
``o = min(now_ms - s)`` (the fastest transit), ``t = (s + o) / 1000 - start``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from groundstation.crazyflie.events import Battery, LinkEvent
from groundstation.flight import safety
from groundstation.flight.sequence import Sequence, Step
from groundstation.flight.trace import Command, FlightTrace
from groundstation.telemetry.session import MergedSample

LAND_SPEED_M_S = 0.4
POLL_S = 0.01
SETTLE_AFTER_LAND_S = 0.5
LIFT_OFF_FRACTION = 0.5  # of the take-off height, reached by the end of the holds after the take-off

# log variable -> trace column; variables not listed keep their firmware name as column name
COLUMN_NAMES = {
    "ctrltarget.x": "target_x",
    "ctrltarget.y": "target_y",
    "ctrltarget.z": "target_z",
    "stateEstimate.x": "state_x",
    "stateEstimate.y": "state_y",
    "stateEstimate.z": "state_z",
    "stabilizer.roll": "roll",
    "stabilizer.pitch": "pitch",
    "stabilizer.yaw": "yaw",
    "gyro.x": "gyro_x",
    "gyro.y": "gyro_y",
    "gyro.z": "gyro_z",
}


class Clock(Protocol):
    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class MonotonicClock:
    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        time.sleep(max(0.0, seconds))


class Commander(Protocol):
    def takeoff(self, absolute_height_m: float, duration_s: float) -> None: ...

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None: ...

    def land(self, absolute_height_m: float, duration_s: float) -> None: ...

    def stop(self) -> None: ...


class Telemetry(Protocol):
    def poll(self) -> tuple[list[MergedSample], list[object]]: ...


@dataclass
class _RunState:
    start_s: float
    rows: list[tuple[int, dict[str, float], tuple[float, float, float] | None]] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    min_offset_ms: float = math.inf
    last_sample_s: float = 0.0
    battery_v: float | None = None
    link_lost: bool = False
    failure: str = ""
    latest: dict[str, float] = field(default_factory=dict)
    position: tuple[float, float, float] | None = None


class FlightRunner:
    """Flies one sequence; ``abort()`` may be called from any thread (a signal handler, the TUI)."""

    def __init__(
        self,
        sequence: Sequence,
        commander: Commander,
        telemetry: Telemetry,
        clock: Clock | None = None,
        position_feed: Callable[[], tuple[float, float, float] | None] | None = None,
        poll_s: float = POLL_S,
    ) -> None:
        self.sequence = sequence
        self.commander = commander
        self.telemetry = telemetry
        self.clock = clock if clock is not None else MonotonicClock()
        self.position_feed = position_feed
        self.poll_s = poll_s
        self._aborts = 0
        self._abort_lock = threading.Lock()

    def abort(self) -> None:
        with self._abort_lock:
            self._aborts += 1

    @property
    def aborts(self) -> int:
        with self._abort_lock:
            return self._aborts

    def fly(self, controller: str) -> FlightTrace:
        """One repetition of the sequence; the trace is marked failed if it did not end as planned."""
        run = _RunState(start_s=self.clock.now())
        run.last_sample_s = run.start_s
        aborts_before = self.aborts
        try:
            if not self._await_telemetry(run, aborts_before):
                run.failure = (
                    f"no telemetry within {self.sequence.safety.telemetry_timeout_s:g} s: not taking off"
                )
                return self._trace(run, controller)
            takeoff: Step | None = None  # judged when the holds after it are over
            for step in self.sequence.steps:
                if takeoff is not None and step.kind != "hold":
                    if not self._took_off(run, takeoff):
                        break
                    takeoff = None
                self._send(run, step)
                if not self._wait(run, step.duration_s, aborts_before):
                    break
                if step.kind == "takeoff":
                    takeoff = step
            else:
                self._wait(run, SETTLE_AFTER_LAND_S, aborts_before, checks=False)
                self.commander.stop()
                run.commands.append(Command(self.clock.now() - run.start_s, "stop"))
        except KeyboardInterrupt:  # where no handler turned Ctrl-C into abort(): the same, land then stop
            run.failure = run.failure or "interrupted by the operator"
            try:
                self._emergency(run, "land", aborts_before)
            except KeyboardInterrupt:
                self.commander.stop()
        except Exception as exc:  # noqa: BLE001 - any failure lands or stops and is kept in the trace
            run.failure = run.failure or f"{type(exc).__name__}: {exc}"
            self._emergency(run, "land", aborts_before)
        return self._trace(run, controller)

    def _await_telemetry(self, run: _RunState, aborts_before: int) -> bool:
        end = self.clock.now() + max(self.sequence.safety.telemetry_timeout_s, 4 * self.poll_s)
        while not run.rows:
            self._poll(run)
            if run.rows:
                break
            if self.clock.now() >= end or self.aborts > aborts_before:
                return False
            self.clock.sleep(self.poll_s)
        run.last_sample_s = self.clock.now()
        return True

    def _send(self, run: _RunState, step: Step) -> None:
        now = self.clock.now() - run.start_s
        if step.kind == "takeoff":
            self.commander.takeoff(step.height_m, step.duration_s)
            xy = run.position[:2] if run.position else (math.nan, math.nan)
            run.commands.append(Command(now, "takeoff", (xy[0], xy[1], step.height_m), step.duration_s))
        elif step.kind == "go_to":
            x, y, z = step.target
            self.commander.go_to(x, y, z, 0.0, step.duration_s)
            run.commands.append(Command(now, "go_to", step.target, step.duration_s, step.measure))
        elif step.kind == "land":
            self.commander.land(step.height_m or 0.0, step.duration_s)
            xy = run.position[:2] if run.position else (math.nan, math.nan)
            run.commands.append(Command(now, "land", (xy[0], xy[1], step.height_m or 0.0), step.duration_s))

    def _took_off(self, run: _RunState, step: Step) -> bool:
        """After the take-off and the holds that follow it the position must have risen by
        ``LIFT_OFF_FRACTION`` of the height; otherwise the firmware ignored the take-off (cflib gets no
        reply to high-level commands) or the Crazyflie cannot climb: the run is failed and landed. An
        unknown position is not judged."""
        if run.position is None or not math.isfinite(run.position[2]) or not run.rows:
            return True
        start_z = next(
            (p[2] for _, _, p in run.rows if p is not None and math.isfinite(p[2])), run.position[2]
        )
        if run.position[2] - start_z >= LIFT_OFF_FRACTION * (step.height_m - start_z):
            return True
        run.failure = (
            f"did not take off: z {run.position[2]:.2f} m after the take-off to {step.height_m:g} m (from "
            f"{start_z:.2f} m) and its holds; the high-level commander may have refused it"
        )
        self._emergency(run, "land", self.aborts)
        return False

    def _wait(self, run: _RunState, duration_s: float, aborts_before: int, checks: bool = True) -> bool:
        """Poll for ``duration_s``; False (after landing or stopping) when safety or an abort ends the run."""
        end = self.clock.now() + duration_s
        while self.clock.now() < end:
            self._poll(run)
            if checks:
                if self.aborts > aborts_before:
                    run.failure = "aborted by the operator"
                    self._emergency(run, "land", aborts_before + 1)
                    return False
                violation = safety.check(self._state(run), self.sequence.safety)
                if violation is not None:
                    run.failure = violation.reason
                    self._emergency(run, violation.action, aborts_before)
                    return False
            self.clock.sleep(min(self.poll_s, max(0.0, end - self.clock.now())))
        return True

    def _emergency(self, run: _RunState, action: str, aborts_allowed: int) -> None:
        """Land from here (a further abort or a tilt past the limit stops), or stop; never raises."""
        try:
            if action == "land" and not run.link_lost:
                height = run.position[2] if run.position and math.isfinite(run.position[2]) else 1.0
                duration = max(height / LAND_SPEED_M_S, 1.0)
                self.commander.land(0.0, duration)
                run.commands.append(Command(self.clock.now() - run.start_s, "land", None, duration))
                end = self.clock.now() + duration + SETTLE_AFTER_LAND_S
                while self.clock.now() < end and self.aborts <= aborts_allowed:
                    self._poll(run)
                    state = self._state(run)
                    if max(abs(state.roll_deg), abs(state.pitch_deg)) > self.sequence.safety.max_tilt_deg:
                        break
                    self.clock.sleep(self.poll_s)
        except Exception as exc:  # noqa: BLE001 - whatever failed, the stop below must still go out
            run.failure += f"; landing failed ({type(exc).__name__}: {exc})"
        try:
            self.commander.stop()
            run.commands.append(Command(self.clock.now() - run.start_s, "stop"))
        except Exception as exc:  # noqa: BLE001 - report it; there is nothing further to try
            run.failure += f"; stop failed ({type(exc).__name__}: {exc})"

    def _poll(self, run: _RunState) -> None:
        samples, events = self.telemetry.poll()
        now = self.clock.now()
        for event in events:
            if isinstance(event, Battery):
                run.battery_v = event.volts
            elif isinstance(event, LinkEvent) and event.state in ("lost", "disconnected", "failed"):
                run.link_lost = True
        if self.position_feed is not None:
            run.position = self.position_feed()
        for sample in samples:
            run.min_offset_ms = min(run.min_offset_ms, now * 1000.0 - sample.time_ms)
            run.latest = sample.values
            if self.position_feed is None:
                run.position = tuple(sample.values.get(f"stateEstimate.{a}", math.nan) for a in "xyz")
            run.rows.append((sample.time_ms, sample.values, run.position))
            run.last_sample_s = now

    def _state(self, run: _RunState) -> safety.FlightState:
        return safety.FlightState(
            position=run.position,
            roll_deg=run.latest.get("stabilizer.roll", 0.0),
            pitch_deg=run.latest.get("stabilizer.pitch", 0.0),
            battery_v=run.battery_v,
            telemetry_age_s=self.clock.now() - run.last_sample_s,
            link_lost=run.link_lost,
        )

    def _trace(self, run: _RunState, controller: str) -> FlightTrace:
        present = {name for _, values, _ in run.rows for name in values}
        names = [n for n in COLUMN_NAMES if n in present] + sorted(present - set(COLUMN_NAMES))
        offset = run.min_offset_ms if math.isfinite(run.min_offset_ms) else 0.0
        time_s = np.array([(stamp + offset) / 1000.0 - run.start_s for stamp, _, _ in run.rows])
        columns = {f"target_{a}": np.full(len(run.rows), math.nan) for a in "xyz"}
        for i, axis in enumerate("xyz"):
            columns[axis] = np.array([p[i] if p else math.nan for _, _, p in run.rows])
        for n in names:
            columns[COLUMN_NAMES.get(n, n)] = np.array([values.get(n, math.nan) for _, values, _ in run.rows])
        return FlightTrace(
            time_s=time_s,
            columns=columns,
            commands=run.commands,
            controller=controller,
            failed=bool(run.failure),
            failure=run.failure,
        )
