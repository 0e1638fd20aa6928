"""Safety checks of a flight in progress: a pure function from what is known now to what to do.

Rules, first match wins (``z`` the measured height, ``limits`` the sequence's SafetyLimits):

1. tilt ``max(|roll|, |pitch|) > max_tilt_deg`` -> stop (a tumbling Crazyflie cannot land);
2. link lost, or no telemetry for ``telemetry_timeout_s`` -> ``limits.link_loss`` (land or stop);
3. position outside the geofence ``[low, high]`` on any axis -> land;
4. battery below ``battery_floor_v`` -> land.

Any *land* becomes *stop* when ``z < stop_below_m``: that close to the floor cutting the motors is safer
than a landing trajectory. An operator abort lands; a second abort stops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from groundstation.flight.sequence import SafetyLimits


@dataclass(frozen=True)
class FlightState:
    position: tuple[float, float, float] | None = None
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    battery_v: float | None = None
    telemetry_age_s: float = 0.0
    link_lost: bool = False


@dataclass(frozen=True)
class Violation:
    reason: str
    action: str  # land | stop


def check(state: FlightState, limits: SafetyLimits) -> Violation | None:
    violation = _first_violation(state, limits)
    if violation is None:
        return None
    low = (
        state.position is not None
        and math.isfinite(state.position[2])
        and state.position[2] < limits.stop_below_m
    )
    if violation.action == "land" and low:
        return Violation(
            f"{violation.reason} (below {limits.stop_below_m:g} m: stopping instead of landing)", "stop"
        )
    return violation


def _first_violation(state: FlightState, limits: SafetyLimits) -> Violation | None:
    tilt = max(abs(state.roll_deg), abs(state.pitch_deg))
    if math.isfinite(tilt) and tilt > limits.max_tilt_deg:
        return Violation(f"tilt {tilt:.0f} deg exceeds {limits.max_tilt_deg:g} deg", "stop")
    if state.link_lost:
        return Violation("link lost", limits.link_loss)
    if state.telemetry_age_s > limits.telemetry_timeout_s:
        return Violation(f"no telemetry for {state.telemetry_age_s:.1f} s", limits.link_loss)
    if state.position is not None:
        for axis, value in zip("xyz", state.position, strict=True):
            low, high = limits.geofence[axis]
            if math.isfinite(value) and not low <= value <= high:
                return Violation(
                    f"{axis} = {value:.2f} m is outside the geofence [{low:g}, {high:g}]", "land"
                )
    if state.battery_v is not None and state.battery_v < limits.battery_floor_v:
        return Violation(f"battery {state.battery_v:.2f} V is below {limits.battery_floor_v:g} V", "land")
    return None
