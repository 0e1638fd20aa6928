"""Flying a sequence over the high-level commander, with an injectable clock, safety and an abort.

The runner sees the Crazyflie through three small interfaces, so a headless simulator (or a test) can
drive it faster than real time: a ``Clock`` (``now``, ``sleep``), a ``Commander`` (cflib's
``HighLevelCommander`` calls: takeoff, go_to, land, stop) and a ``Telemetry`` (``poll()`` -> merged log
samples and other events since the last poll). Every ``poll_s`` of clock time it polls, records the
samples, builds a ``FlightState`` and asks ``safety.check``. Before the take-off it checks the plan again
from the measured start (``safety.check_sequence``), and no command whose target is outside the
geofence is sent. On a violation or a cancel (``cancel``, a CancelToken) it lands under supervision
(``safety.landing_decision``: descend, watch z, cut only near the ground, a timed landing when the
height is unknown) and marks the run failed with the reason; the ``cut`` token, the operator's second
request, cuts at once. The sequence's own final landing is supervised the same way. A take-off after
which (and after the holds that follow it) the position has not risen by half the height fails the run
too (cflib gets no reply to high-level commands, so a refused take-off is seen only this way). Any
exception inside a run does the same, and so does a KeyboardInterrupt where no signal handler turned
Ctrl-C into a cancel (a second one cuts), so a failed run is always kept.

Time: commands are stamped with clock time since the run began. Samples carry the firmware's
unwrapped millisecond stamp ``s``; they are put on the same axis with the smallest observed offset
``o = min(now_ms - s)`` (the fastest transit), ``t = (s + o) / 1000 - start``.
"""

from __future__ import annotations

import math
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
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError

POLL_S = 0.01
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
    known_z: float = math.nan  # the last finite measured height
    target: tuple[float, float, float] | None = None  # the last commanded target
    last_command_s: float = 0.0


class FlightRunner:
    """Flies one sequence. ``cancel`` (a CancelToken, set from any thread: a signal handler, the TUI) lands
    the run; ``cut`` is the operator's second request, which cuts the motors at any height."""

    def __init__(
        self,
        sequence: Sequence,
        commander: Commander,
        telemetry: Telemetry,
        clock: Clock | None = None,
        position_feed: Callable[[], tuple[float, float, float] | None] | None = None,
        poll_s: float = POLL_S,
        cancel: CancelToken | None = None,
        cut: CancelToken | None = None,
    ) -> None:
        self.sequence = sequence
        self.commander = commander
        self.telemetry = telemetry
        self.clock = clock if clock is not None else MonotonicClock()
        self.position_feed = position_feed
        self.poll_s = poll_s
        self.cancel = cancel if cancel is not None else CancelToken()
        self.cut = cut if cut is not None else CancelToken()

    def fly(self, controller: str) -> FlightTrace:
        """One repetition of the sequence; the trace is marked failed if it did not end as planned."""
        run = _RunState(start_s=self.clock.now())
        run.last_sample_s = run.start_s
        try:
            if not self._await_telemetry(run):
                run.failure = (
                    f"{self.cancel.reason}: not taking off"
                    if self.cancel.cancelled
                    else f"no telemetry within {self.sequence.safety.telemetry_timeout_s:g} s: not taking off"
                )
                return self._trace(run, controller)
            start = run.position if run.position and all(map(math.isfinite, run.position)) else None
            if start is not None:  # the plan again, from where the Crazyflie really is
                try:
                    safety.check_sequence(self.sequence, start)
                except UserFacingError as exc:
                    run.failure = f"not taking off: {exc}"
                    return self._trace(run, controller)
            takeoff: Step | None = None  # judged when the holds after it are over
            last = len(self.sequence.steps) - 1
            for index, step in enumerate(self.sequence.steps):
                if takeoff is not None and step.kind != "hold":
                    if not self._took_off(run, takeoff):
                        break
                    takeoff = None
                if not self._send(run, step):
                    break
                if index == last:  # the final landing: supervised, cut on the ground
                    self._land_supervised(run, step.duration_s, run.last_command_s, final=True)
                    break
                if not self._wait(run, step.duration_s):
                    break
                if step.kind == "takeoff":
                    takeoff = step
        except KeyboardInterrupt:  # where no handler turned Ctrl-C into a cancel: the same, land then stop
            run.failure = run.failure or "interrupted by the operator"
            try:
                self._emergency(run, "land")
            except KeyboardInterrupt:
                self.cut.cancel("interrupted twice")
                self._cut(run)
        except Exception as exc:  # noqa: BLE001 - any failure lands or stops and is kept in the trace
            run.failure = run.failure or f"{type(exc).__name__}: {exc}"
            self._emergency(run, "land")
        return self._trace(run, controller)

    def _await_telemetry(self, run: _RunState) -> bool:
        end = self.clock.now() + max(self.sequence.safety.telemetry_timeout_s, 4 * self.poll_s)
        while not run.rows:
            self._poll(run)
            if run.rows:
                break
            if self.clock.now() >= end or self.cancel.cancelled:
                return False
            self.clock.sleep(self.poll_s)
        run.last_sample_s = self.clock.now()
        return not self.cancel.cancelled

    def _send(self, run: _RunState, step: Step) -> bool:
        """Send the step's command unless its target is outside the geofence (then land: False)."""
        now = self.clock.now() - run.start_s
        xy = run.position[:2] if run.position else (math.nan, math.nan)
        if step.kind == "hold":
            return True
        target = step.target if step.kind == "go_to" else (xy[0], xy[1], step.height_m or 0.0)
        outside = safety.outside_fence(target, self.sequence.safety)
        if outside:
            run.failure = f"{step.kind} not sent: its target's {outside}"
            self._emergency(run, "land")
            return False
        if step.kind == "takeoff":
            self.commander.takeoff(step.height_m, step.duration_s)
            run.commands.append(Command(now, "takeoff", target, step.duration_s))
        elif step.kind == "go_to":
            x, y, z = step.target
            self.commander.go_to(x, y, z, 0.0, step.duration_s)
            run.commands.append(Command(now, "go_to", step.target, step.duration_s, step.measure))
        elif step.kind == "land":
            self.commander.land(step.height_m or 0.0, step.duration_s)
            run.commands.append(Command(now, "land", target, step.duration_s))
        run.target = target
        run.last_command_s = self.clock.now()
        return True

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
        self._emergency(run, "land")
        return False

    def _wait(self, run: _RunState, duration_s: float) -> bool:
        """Poll for ``duration_s``; False (after landing or stopping) when safety or a cancel ends the run."""
        end = self.clock.now() + duration_s
        while self.clock.now() < end:
            self._poll(run)
            if self.cancel.cancelled or self.cut.cancelled:
                run.failure = f"aborted by the operator ({self.cancel.reason or self.cut.reason})"
                self._emergency(run, "land")
                return False
            violation = safety.check(self._state(run), self.sequence.safety)
            if violation is not None:
                run.failure = violation.reason
                self._emergency(run, violation.action)
                return False
            self.clock.sleep(min(self.poll_s, max(0.0, end - self.clock.now())))
        return True

    def _emergency(self, run: _RunState, action: str, attempt: int = 1) -> None:
        """Land under supervision from here, or (``stop``: a tilt past the limit) cut; never raises. A
        landing that fails (the commander raised) is tried once more; after that the motors are cut only
        if the Crazyflie is known to be below ``stop_below_m``."""
        try:
            if action == "stop":
                self._cut(run)
                return
            fresh = self._fresh_position(run)
            if fresh is not None and fresh[2] < self.sequence.safety.stop_below_m:
                self._note(
                    run, f"below {self.sequence.safety.stop_below_m:g} m: cut instead of a landing", False
                )
                self._cut(run)
                return
            if fresh is not None and safety.outside_fence(fresh, self.sequence.safety, axes="xy"):
                self._return_inside(run, fresh)
            height = fresh[2] if fresh is not None else self._height_bound(run)
            duration = safety.land_duration(height)
            self.commander.land(0.0, duration)
            run.commands.append(Command(self.clock.now() - run.start_s, "land", None, duration))
            run.last_command_s = self.clock.now()
            self._land_supervised(run, duration, run.last_command_s, final=False)
        except Exception as exc:  # noqa: BLE001 - whatever failed, the Crazyflie must still come down
            self._note(run, f"landing failed ({type(exc).__name__}: {exc})", False)
            if attempt < 2:
                self._emergency(run, action, attempt + 1)
                return
            fresh = self._fresh_position(run)
            if self.cut.cancelled or (fresh is not None and fresh[2] < self.sequence.safety.stop_below_m):
                self._cut(run)
            else:
                self._note(run, "motors not cut: the height is not known to be near the ground", False)

    def _land_supervised(self, run: _RunState, duration: float, sent_s: float, final: bool) -> None:
        """Watch a landing until ``safety.landing_decision`` cuts or gives up (rules in safety.py)."""
        limits, replans = self.sequence.safety, 0
        while True:
            self._poll(run)
            fresh = self._fresh_position(run)
            decision = safety.landing_decision(
                safety.LandingState(
                    elapsed_s=self.clock.now() - sent_s,
                    planned_s=duration,
                    position=fresh,
                    tilt_deg=self._tilt(run) if fresh is not None else 0.0,
                    cut_requested=self.cut.cancelled,
                    replans=replans,
                ),
                limits,
            )
            if decision.action == "cut":
                if decision.reason:
                    self._note(run, decision.reason, final)
                self._cut(run)
                return
            if decision.action == "give_up":
                self._note(run, decision.reason, final)
                return
            if decision.action == "replan":
                replans += 1
                self._note(run, decision.reason, final)
                if safety.outside_fence(fresh, limits, axes="xy"):
                    self._return_inside(run, fresh)
                fresh = self._fresh_position(run)
                duration = safety.land_duration(fresh[2] if fresh else self._height_bound(run))
                self.commander.land(0.0, duration)
                run.commands.append(Command(self.clock.now() - run.start_s, "land", None, duration))
                sent_s = run.last_command_s = self.clock.now()
                continue
            if final and not self.cut.cancelled and (self.cancel.cancelled or self._violation(run)):
                # the sequence's own landing goes on; an abort or a violation now only fails the run
                run.failure = (
                    run.failure or self._violation(run) or f"aborted by the operator ({self.cancel.reason})"
                )
            self.clock.sleep(self.poll_s)

    def _return_inside(self, run: _RunState, position) -> None:
        """A go_to back inside the fence (its margin in) at the current height, waited out while the cut
        request, the tilt and the telemetry are watched."""
        goal = safety.inside_point(position, self.sequence.safety)
        distance = math.dist(goal, position)
        duration = max(distance / safety.RETURN_SPEED_M_S, safety.MIN_LAND_S)
        self.commander.go_to(*goal, 0.0, duration)
        run.commands.append(Command(self.clock.now() - run.start_s, "go_to", goal, duration))
        run.target = goal
        end = self.clock.now() + duration
        while self.clock.now() < end and not self.cut.cancelled:
            self._poll(run)
            if self._fresh_position(run) is None:
                return  # blind: land (timed) from here
            if self._tilt(run) > self.sequence.safety.max_tilt_deg:
                return
            self.clock.sleep(self.poll_s)

    def _cut(self, run: _RunState) -> None:
        try:
            self.commander.stop()
            run.commands.append(Command(self.clock.now() - run.start_s, "stop"))
        except Exception as exc:  # noqa: BLE001 - report it; there is nothing further to try
            run.failure += f"; stop failed ({type(exc).__name__}: {exc})"

    def _note(self, run: _RunState, text: str, final: bool) -> None:
        if final and not run.failure:
            run.failure = text
        elif text not in run.failure:
            run.failure = f"{run.failure}; {text}" if run.failure else text

    def _violation(self, run: _RunState) -> str:
        state = self._state(run)
        if state.link_lost or state.telemetry_age_s > self.sequence.safety.telemetry_timeout_s:
            return "link lost" if state.link_lost else f"no telemetry for {state.telemetry_age_s:.1f} s"
        outside = safety.outside_fence(state.position, self.sequence.safety)
        return outside or ""

    def _fresh_position(self, run: _RunState) -> tuple[float, float, float] | None:
        """The measured position while telemetry is fresh and the link up, else None (unknown)."""
        age = self.clock.now() - run.last_sample_s
        if run.link_lost or age > self.sequence.safety.telemetry_timeout_s or run.position is None:
            return None
        return run.position if all(math.isfinite(v) for v in run.position) else None

    def _height_bound(self, run: _RunState) -> float:
        """The highest the Crazyflie can be at when its height is unknown: the last measured height or the
        last commanded target's, whichever is higher (the fence's ceiling when neither is known)."""
        known = [v for v in (run.known_z, run.target[2] if run.target else math.nan) if math.isfinite(v)]
        return max(known) if known else self.sequence.safety.geofence["z"][1]

    def _tilt(self, run: _RunState) -> float:
        return max(abs(run.latest.get("stabilizer.roll", 0.0)), abs(run.latest.get("stabilizer.pitch", 0.0)))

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
        if run.position is not None and math.isfinite(run.position[2]):
            run.known_z = run.position[2]

    def _state(self, run: _RunState) -> safety.FlightState:
        target = tuple(run.latest.get(f"ctrltarget.{a}", math.nan) for a in "xyz")
        return safety.FlightState(
            position=run.position,
            roll_deg=run.latest.get("stabilizer.roll", 0.0),
            pitch_deg=run.latest.get("stabilizer.pitch", 0.0),
            battery_v=run.battery_v,
            telemetry_age_s=self.clock.now() - run.last_sample_s,
            link_lost=run.link_lost,
            target=target,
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
