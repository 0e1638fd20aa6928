"""Flight safety as pure functions: a sequence's plan before take-off, a flight in progress, and the
supervised emergency landing. The rules and their thresholds are written down in docs/flight-tests.md
("Safety"); this docstring is their short form.

**Before take-off** (``check_sequence``; at load, in ``fly`` before connecting, in the TUI, and again in
the runner from the measured start position): the geofence holds the take-off point (the origin of the
position source's frame unless the measured start is known) ``FENCE_MARGIN_M`` inside its walls; every
target, take-off height and land height, and the high-level commander's whole path (each piece sampled
every ``PLAN_SAMPLE_S`` with the planner's own polynomial, ``neurocf_common.hl_plan``), lies inside the
geofence shrunk by ``FENCE_MARGIN_M`` on x, y and the ceiling (the floor bound is used as it is: landings
end on it); the planned speed never exceeds ``MAX_PLANNED_SPEED_M_S``.

**In flight** (``check``), first match wins:

1. tilt ``max(|roll|, |pitch|) > max_tilt_deg`` -> stop (a tumbling Crazyflie cannot land);
2. link lost, or no telemetry for ``telemetry_timeout_s`` -> land (timed: see below);
3. measured position or logged target (``ctrltarget``) outside the geofence -> land;
4. battery below ``battery_floor_v`` -> land.

**Emergency landing** (``landing_decision``, checked every poll while landing), first match wins:

1. the operator asked a second time -> cut now, at any height;
2. tilt above ``max_tilt_deg`` (fresh telemetry) -> cut;
3. measured height (fresh) below ``stop_below_m`` once the land command's duration plus ``SETTLE_S`` has
   passed -> cut: on the ground (a landing that begins below ``stop_below_m`` cuts at once: that close to
   the floor a cut is safer than a trajectory);
4. telemetry stalled (position unknown): the landing goes on, timed; cut once the land command's duration
   (planned from the highest height the Crazyflie can be at, at ``LAND_SPEED_M_S``) plus
   ``SETTLE_S + STALL_GRACE_S`` has passed without a fresh height;
5. measured position outside the fence horizontally -> re-plan (back inside, then land);
6. still above ``stop_below_m`` ``OVERDUE_S`` after the landing should have ended -> re-plan (land again
   from where it is), at most ``MAX_REPLANS`` times; then supervision ends without a cut, the motors
   running (the firmware's planner has ended the landing; the operator may abort twice to cut);
7. otherwise the landing continues.

So above ``stop_below_m`` the motors are cut only on the operator's second request, on a tilt past the
limit, or when the height is unknown and the timed landing is over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import polynomial

from neurocf_common.errors import UserFacingError
from neurocf_common.hl_plan import poly7_nojerk

if TYPE_CHECKING:  # sequence.py imports this module to check what it parsed
    from groundstation.flight.sequence import SafetyLimits, Sequence

FENCE_MARGIN_M = 0.1
PLAN_SAMPLE_S = 0.02
PLAN_TOLERANCE_M = 1e-6  # the polynomial's rounding (its end lands 1e-14 m off the target)
MAX_PLANNED_SPEED_M_S = 2.0
ORIGIN = (0.0, 0.0, 0.0)

LAND_SPEED_M_S = 0.4  # as the firmware patch's failsafe lands (cf_firmware_patch/src/snn_failsafe.h)
MIN_LAND_S = 1.0
SETTLE_S = 0.5
STALL_GRACE_S = 1.0
OVERDUE_S = 2.0
MAX_REPLANS = 2
RETURN_SPEED_M_S = 0.5


def land_duration(height_m: float) -> float:
    """``max(height / LAND_SPEED_M_S, MIN_LAND_S)``, the firmware failsafe's rule; a non-finite height
    gives the minimum."""
    if not math.isfinite(height_m) or height_m <= 0:
        return MIN_LAND_S
    return max(height_m / LAND_SPEED_M_S, MIN_LAND_S)


# ---------------------------------------------------------------------------------------- before take-off
def fence_bounds(limits: SafetyLimits, axis: str, margin: float = FENCE_MARGIN_M) -> tuple[float, float]:
    """The part of the fence a plan may use on ``axis``: the margin inside each wall except the floor."""
    low, high = limits.geofence[axis]
    return (low if axis == "z" else low + margin), high - margin


def _fence_text(limits: SafetyLimits, axis: str) -> str:
    low, high = limits.geofence[axis]
    use_low, use_high = fence_bounds(limits, axis)
    return (
        f"the geofence {axis} [{low:g}, {high:g}] less its {FENCE_MARGIN_M:g} m margin, i.e."
        f" [{use_low:g}, {use_high:g}]"
    )


def _outside(limits: SafetyLimits, point: tuple[float, float, float], tolerance: float = 0.0) -> str | None:
    """The first axis of ``point`` outside the usable fence (by more than ``tolerance``), or None."""
    for axis, value in zip("xyz", point, strict=True):
        low, high = fence_bounds(limits, axis)
        if not low - tolerance <= value <= high + tolerance:
            return f"{axis} = {value:g} m is outside {_fence_text(limits, axis)}"
    return None


def check_sequence(sequence: Sequence, start: tuple[float, float, float] | None = None) -> None:
    """Raise ``UserFacingError`` naming the step (index and kind) and the bound when the plan leaves the
    geofence (with its margin) or goes too fast; ``start`` is the take-off point (default the origin)."""
    limits, source = sequence.safety, sequence.source or sequence.name
    start = ORIGIN if start is None else tuple(float(v) for v in start)
    if not all(math.isfinite(v) for v in start):
        raise UserFacingError(f"{source}: the take-off point {start} is not a finite position")
    for axis, value in zip("xy", start[:2], strict=True):
        low, high = fence_bounds(limits, axis)
        if not low <= value <= high:
            raise UserFacingError(
                f"{source}: the take-off point {axis} = {value:g} m is outside {_fence_text(limits, axis)}"
            )
    low_z, high_z = limits.geofence["z"]
    if not low_z <= start[2] < high_z - FENCE_MARGIN_M:
        raise UserFacingError(
            f"{source}: the take-off point z = {start[2]:g} m is outside the geofence z [{low_z:g},"
            f" {high_z:g}] less its margin"
        )
    position = start
    for repetition in range(min(sequence.repetitions, 2)):  # the second starts where the first landed
        for index, step in enumerate(sequence.steps, start=1):
            where = f"{source} step {index} ({step.kind})" + (
                f", repetition {repetition + 1}" if repetition else ""
            )
            target = planned_target(step, position)
            if target is None:
                continue
            outside = _outside(limits, target)
            if outside:
                what = {"takeoff": "take-off height", "land": "landing point", "go_to": "target"}[step.kind]
                raise UserFacingError(f"{where}: the {what}'s {outside}")
            times, points, speeds = sample_piece(position, target, step.duration_s)
            low = np.array([fence_bounds(limits, a)[0] for a in "xyz"]) - PLAN_TOLERANCE_M
            high = np.array([fence_bounds(limits, a)[1] for a in "xyz"]) + PLAN_TOLERANCE_M
            bad = np.flatnonzero(((points < low) | (points > high)).any(axis=1))
            if bad.size:
                i = int(bad[0])
                outside = _outside(limits, tuple(points[i]), PLAN_TOLERANCE_M)
                raise UserFacingError(
                    f"{where}: the planned path {times[i]:.2f} s into the step has {outside}"
                )
            if speeds.max() > MAX_PLANNED_SPEED_M_S:
                raise UserFacingError(
                    f"{where}: the planned speed reaches {speeds.max():.2f} m/s, above"
                    f" {MAX_PLANNED_SPEED_M_S:g} m/s (a longer duration slows it)"
                )
            position = target


def planned_target(step, position: tuple[float, float, float]) -> tuple[float, float, float] | None:
    """Where the high-level commander's piece for ``step`` ends, starting from ``position`` (None: a hold)."""
    if step.kind == "go_to":
        return tuple(step.target)
    if step.kind in ("takeoff", "land"):
        return (position[0], position[1], float(step.height_m or 0.0))
    return None


def sample_piece(start, target, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, positions (n x 3) and speeds along the planner's piece from ``start`` at rest to ``target``
    at rest (every step waits out its duration, so each piece starts from rest), every ``PLAN_SAMPLE_S``
    and at the end: the coefficients of ``hl_plan.poly7_nojerk``, evaluated at all times at once."""
    coeffs = [poly7_nojerk(duration_s, start[k], 0.0, 0.0, target[k], 0.0, 0.0) for k in range(3)]
    count = max(2, math.ceil(duration_s / PLAN_SAMPLE_S) + 1)
    times = np.minimum(np.arange(count) * PLAN_SAMPLE_S, duration_s)
    positions = np.stack([polynomial.polyval(times, c) for c in coeffs], axis=1)
    velocities = np.stack([polynomial.polyval(times, polynomial.polyder(c)) for c in coeffs], axis=1)
    return times, positions, np.sqrt((velocities**2).sum(axis=1))


# -------------------------------------------------------------------------------------------- in flight
@dataclass(frozen=True)
class FlightState:
    position: tuple[float, float, float] | None = None
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    battery_v: float | None = None
    telemetry_age_s: float = 0.0
    link_lost: bool = False
    target: tuple[float, float, float] | None = None  # the logged controller target (ctrltarget.*)


@dataclass(frozen=True)
class Violation:
    reason: str
    action: str  # land | stop


def check(state: FlightState, limits: SafetyLimits) -> Violation | None:
    tilt = max(abs(state.roll_deg), abs(state.pitch_deg))
    if math.isfinite(tilt) and tilt > limits.max_tilt_deg:
        return Violation(f"tilt {tilt:.0f} deg exceeds {limits.max_tilt_deg:g} deg", "stop")
    if state.link_lost:
        return Violation("link lost", "land")
    if state.telemetry_age_s > limits.telemetry_timeout_s:
        return Violation(f"no telemetry for {state.telemetry_age_s:.1f} s", "land")
    for what, point in (("", state.position), ("target ", state.target)):
        outside = outside_fence(point, limits)
        if outside:
            return Violation(f"{what}{outside}", "land")
    if state.battery_v is not None and state.battery_v < limits.battery_floor_v:
        return Violation(f"battery {state.battery_v:.2f} V is below {limits.battery_floor_v:g} V", "land")
    return None


def outside_fence(point, limits: SafetyLimits, axes: str = "xyz") -> str | None:
    """The first of ``axes`` of ``point`` outside the geofence itself (no margin), as words, or None."""
    if point is None:
        return None
    for axis, value in zip("xyz", point, strict=True):
        low, high = limits.geofence[axis]
        if axis in axes and math.isfinite(value) and not low <= value <= high:
            return f"{axis} = {value:.2f} m is outside the geofence [{low:g}, {high:g}]"
    return None


def inside_point(point, limits: SafetyLimits) -> tuple[float, float, float]:
    """``point`` moved onto the nearest point of the fence less its margin (z kept above the floor)."""
    result = []
    for axis, value in zip("xyz", point, strict=True):
        low, high = fence_bounds(limits, axis)
        if axis == "z":
            low = max(low, 0.0)
        result.append(min(max(value, low), high) if math.isfinite(value) else max(low, 0.0))
    return tuple(result)


# ------------------------------------------------------------------------------------ emergency landing
@dataclass(frozen=True)
class LandingState:
    elapsed_s: float  # since the current land command went out
    planned_s: float  # that land command's duration
    position: tuple[float, float, float] | None  # measured, None when telemetry is stale or unknown
    tilt_deg: float  # from fresh telemetry (0 when stale)
    cut_requested: bool  # the operator asked a second time
    replans: int


@dataclass(frozen=True)
class LandingDecision:
    action: str  # cut | replan | give_up | continue
    reason: str = ""


def landing_decision(state: LandingState, limits: SafetyLimits) -> LandingDecision:
    """What to do now during a supervised landing (rules in the module docstring)."""
    if state.cut_requested:
        return LandingDecision("cut", "the operator asked again: motors cut")
    if math.isfinite(state.tilt_deg) and state.tilt_deg > limits.max_tilt_deg:
        return LandingDecision("cut", f"tilt {state.tilt_deg:.0f} deg during the landing: motors cut")
    due = state.planned_s + SETTLE_S
    if state.position is None or not all(math.isfinite(v) for v in state.position):
        if state.elapsed_s >= due + STALL_GRACE_S:
            return LandingDecision(
                "cut", f"height unknown; motors cut after the timed landing ({state.elapsed_s:.1f} s)"
            )
        return LandingDecision("continue")
    z = state.position[2]
    if z < limits.stop_below_m:
        return LandingDecision("cut") if state.elapsed_s >= due else LandingDecision("continue")
    outside = outside_fence(state.position, limits, axes="xy")
    if outside and state.replans < MAX_REPLANS:
        return LandingDecision("replan", f"{outside} during the landing: back inside, then down")
    if state.elapsed_s >= due + OVERDUE_S:
        if state.replans < MAX_REPLANS:
            return LandingDecision(
                "replan", f"still at z = {z:.2f} m after {state.elapsed_s:.1f} s: landing again"
            )
        return LandingDecision(
            "give_up",
            f"still at z = {z:.2f} m after {MAX_REPLANS + 1} landings: motors not cut above"
            f" {limits.stop_below_m:g} m (abort twice to cut)",
        )
    return LandingDecision("continue")
