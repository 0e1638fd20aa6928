"""Step-response metrics of a position test, per axis, and their summary over runs.

The measured step is the go_to marked ``measure`` in the sequence, else the first go_to after take-off.
``p0`` is the logged target at its send time (the previous command's target if none was logged) and
``p1`` its target. A command takes effect when the logged target has
moved ``START_FRACTION`` (1 %) of the command's move: ``t0`` is that time for the step (first sample
after sending with ``|target - p0| >= 0.01 * |p1 - p0|`` on the axis that moves most) and ``t1`` the same
for the next command (the target leaving ``p1``; its send time if it does not move the target). Taking
both from the logged target makes runs of this runner and the authors' logs, which hold no commands,
comparable: on the authors' data it reproduces their published medians. For each axis with step
``d = p1 - p0`` and sign ``s = sign(d)``:

- rise time: the first ``t >= t0`` with ``s * (p(t) - p0) >= 0.9 * |d|``, minus ``t0``;
- overshoot: ``max(0, max over [t0, t1] of s * (p(t) - p1))`` in metres;
- settling time: the first ``t`` after which ``|p(t) - p1| <= max(0.05 * |d|, 0.01 m)`` holds until
  ``t1``, minus ``t0`` (None if it never settles);
- hold RMS: ``sqrt(mean((p - target)^2))`` over ``[ta + 2 s, t1]`` with ``ta`` the first time the
  stepped axis reaches ``p1``; every axis uses the same window, so a step in x also gives the y and z
  hold errors. ``target`` is the logged target at each sample.

Rise, overshoot and settling are only defined for axes that step by at least ``MIN_STEP_M``; the others
are None. The summary over the runs not marked failed gives the median of rise, overshoot and settling,
and for the hold the RMS over the hold samples of all runs together (``sqrt(sum e^2 / sum n)``), which
weighs each sample equally.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass

import numpy as np

from groundstation.flight.trace import AXES, FlightTrace
from neurocf_common.errors import UserFacingError

RISE_FRACTION = 0.9
START_FRACTION = 0.01
HOLD_DELAY_S = 2.0
SETTLING_FRACTION = 0.05
SETTLING_FLOOR_M = 0.01
MIN_STEP_M = 0.05
MOVING_KINDS = ("takeoff", "go_to", "land")


@dataclass(frozen=True)
class AxisMetrics:
    rise_s: float | None
    overshoot_m: float | None
    settling_s: float | None
    rms_hold_m: float | None
    hold_samples: int = 0
    hold_square_sum: float = 0.0


@dataclass(frozen=True)
class StepWindow:
    """The measured step: when it took effect, when the next command did, and from where to where."""

    start_s: float
    end_s: float
    origin: tuple[float, float, float]
    goal: tuple[float, float, float]


def _target(trace: FlightTrace) -> np.ndarray:
    return np.column_stack([trace.column(f"target_{a}") for a in AXES])


def effect_time(trace: FlightTrace, sent_s: float, origin, goal) -> float:
    """First sample at or after ``sent_s`` where the target has moved 1 % of ``goal - origin``."""
    move = np.asarray(goal, dtype=float) - np.asarray(origin, dtype=float)
    axis = int(np.argmax(np.abs(move)))
    if abs(move[axis]) < 1e-9:
        return sent_s
    target = trace.column(f"target_{AXES[axis]}")
    progress = (target - origin[axis]) / move[axis]
    moved = np.flatnonzero((trace.time_s >= sent_s) & (progress >= START_FRACTION))
    return float(trace.time_s[moved[0]]) if moved.size else sent_s


def find_step(trace: FlightTrace) -> StepWindow:
    commands = sorted(trace.commands, key=lambda c: c.time_s)
    go_tos = [i for i, c in enumerate(commands) if c.kind == "go_to" and c.target is not None]
    if not go_tos:
        raise UserFacingError(f"{trace.label}: no go_to command to measure a step response on")
    marked = [i for i in go_tos if commands[i].measure]
    index = marked[0] if marked else go_tos[0]
    step = commands[index]
    before = np.searchsorted(trace.time_s, step.time_s, side="right") - 1
    logged = _target(trace)[before] if before >= 0 else np.full(3, np.nan)
    previous = [c for c in commands[:index] if c.target is not None]
    if np.all(np.isfinite(logged)):
        origin = tuple(float(v) for v in logged)
    elif previous and all(math.isfinite(v) for v in previous[-1].target):
        origin = tuple(previous[-1].target)
    else:
        raise UserFacingError(f"{trace.label}: no target logged before the measured go_to")
    goal = tuple(step.target)
    start_s = effect_time(trace, step.time_s, origin, goal)
    following = [c for c in commands[index + 1 :] if c.time_s >= step.time_s]
    if not following:
        end_s = float(trace.time_s[-1])
    else:
        after = following[0]
        if after.kind in MOVING_KINDS and after.target is not None:
            end_s = effect_time(trace, after.time_s, goal, after.target)
        else:
            end_s = after.time_s
    return StepWindow(start_s, end_s, origin, goal)


def axis_step_metrics(
    time_s: np.ndarray, position: np.ndarray, origin: float, goal: float, start_s: float, end_s: float
) -> tuple[float | None, float | None, float | None]:
    """Rise time, overshoot and settling time of one axis (see the module docstring)."""
    step = goal - origin
    if abs(step) < MIN_STEP_M:
        return None, None, None
    sign = math.copysign(1.0, step)
    window = (time_s >= start_s) & (time_s <= end_s)
    t, p = time_s[window], position[window]
    if t.size == 0:
        return None, None, None
    progress = sign * (p - origin)
    reached = np.flatnonzero(progress >= RISE_FRACTION * abs(step))
    rise = float(t[reached[0]] - start_s) if reached.size else None
    overshoot = float(max(0.0, np.max(sign * (p - goal))))
    band = max(SETTLING_FRACTION * abs(step), SETTLING_FLOOR_M)
    outside = np.flatnonzero(np.abs(p - goal) > band)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] + 1 < t.size:
        settling = float(t[outside[-1] + 1] - start_s)
    else:
        settling = None
    return rise, overshoot, settling


def hold_window(trace: FlightTrace, step: StepWindow) -> tuple[float, float] | None:
    """``[ta + 2 s, t1]`` with ``ta`` the first time the most-stepping axis reaches its goal."""
    deltas = [g - o for g, o in zip(step.goal, step.origin, strict=True)]
    axis = int(np.argmax(np.abs(deltas)))
    if abs(deltas[axis]) < MIN_STEP_M:
        start = step.start_s + HOLD_DELAY_S
    else:
        sign = math.copysign(1.0, deltas[axis])
        position = trace.column(AXES[axis])
        after = (trace.time_s >= step.start_s) & (trace.time_s <= step.end_s)
        reached = np.flatnonzero(after & (sign * (position - step.goal[axis]) >= 0))
        if reached.size == 0:
            return None
        start = float(trace.time_s[reached[0]]) + HOLD_DELAY_S
    return (start, step.end_s) if start < step.end_s else None


def run_metrics(trace: FlightTrace) -> dict[str, AxisMetrics]:
    """Per-axis metrics of one run."""
    step = find_step(trace)
    hold = hold_window(trace, step)
    result = {}
    for i, axis in enumerate(AXES):
        position = trace.column(axis)
        rise, overshoot, settling = axis_step_metrics(
            trace.time_s, position, step.origin[i], step.goal[i], step.start_s, step.end_s
        )
        rms, count, square_sum = None, 0, 0.0
        if hold is not None:
            inside = (trace.time_s >= hold[0]) & (trace.time_s <= hold[1]) & np.isfinite(position)
            count = int(inside.sum())
            if count:
                error = position[inside] - trace.column(f"target_{axis}")[inside]
                square_sum = float(np.sum(error**2))
                rms = math.sqrt(square_sum / count)
        result[axis] = AxisMetrics(rise, overshoot, settling, rms, count, square_sum)
    return result


def _median(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return float(statistics.median(present)) if present else None


def summarise(traces: list[FlightTrace]) -> dict:
    """``{"runs": N, "failed": k, "axes": {axis: {metric: value}}}`` over the runs not marked failed."""
    good = [t for t in traces if not t.failed]
    per_run = [run_metrics(t) for t in good]
    axes = {}
    for axis in AXES:
        metrics = [m[axis] for m in per_run]
        samples = sum(m.hold_samples for m in metrics)
        axes[axis] = {
            "rise_s": _median([m.rise_s for m in metrics]),
            "overshoot_m": _median([m.overshoot_m for m in metrics]),
            "settling_s": _median([m.settling_s for m in metrics]),
            "rms_hold_m": math.sqrt(sum(m.hold_square_sum for m in metrics) / samples) if samples else None,
        }
    return {"runs": len(traces), "failed": len(traces) - len(good), "axes": axes}


def run_summary(metrics: dict[str, AxisMetrics]) -> dict:
    """One run's metrics in the summary's shape (without the pooling fields)."""
    return {
        axis: {k: v for k, v in asdict(m).items() if k not in ("hold_samples", "hold_square_sum")}
        for axis, m in metrics.items()
    }
