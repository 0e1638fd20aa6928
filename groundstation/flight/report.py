"""Reports over runs: summaries per controller side by side, as text, JSON and a PNG.

The figure follows the paper's: one panel per controller (SNN left, PID right), time from the measured
step's start, every run's target in red and position in blue along the stepped axis, and an inset
magnifying the approach to the setpoint. It is drawn with matplotlib's Agg canvas and never opens a
display.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from groundstation.flight.metrics import find_step, hold_window, summarise
from groundstation.flight.trace import AXES, FlightTrace
from neurocf_common.errors import UserFacingError

CONTROLLER_ORDER = ("snn", "pid", "unknown")
METRICS = (
    ("rise_s", "rise time", "s", 1.0),
    ("overshoot_m", "overshoot", "mm", 1000.0),
    ("settling_s", "settling time", "s", 1.0),
    ("rms_hold_m", "hold RMS", "mm", 1000.0),
)


def by_controller(traces: list[FlightTrace]) -> dict[str, list[FlightTrace]]:
    groups: dict[str, list[FlightTrace]] = {}
    for trace in traces:
        groups.setdefault(trace.controller, []).append(trace)
    return {k: groups[k] for k in sorted(groups, key=lambda c: (CONTROLLER_ORDER + (c,)).index(c))}


def report(traces: list[FlightTrace]) -> dict:
    """The summary of all runs (``runs``, ``failed``, ``axes``) plus ``controllers``: one per controller."""
    if not traces:
        raise UserFacingError("no runs to report on")
    result = summarise(traces)
    result["controllers"] = {name: summarise(group) for name, group in by_controller(traces).items()}
    return result


def format_text(result: dict) -> str:
    controllers = list(result["controllers"])
    header = f"{'':24}" + "".join(f"{name.upper():>12}" for name in controllers)
    lines = [header]
    counts = "".join(
        f"{summary['runs'] - summary['failed']:>5} of {summary['runs']:<4}"
        for summary in result["controllers"].values()
    )
    lines.append(f"{'runs measured':24}{counts}")
    for axis in AXES:
        for key, label, unit, scale in METRICS:
            values = [result["controllers"][c]["axes"][axis][key] for c in controllers]
            if all(v is None for v in values):
                continue
            cells = "".join(
                f"{'-':>12}" if v is None else f"{v * scale:>12.{3 if unit == 's' else 1}f}" for v in values
            )
            lines.append(f"{axis} {label + ' (' + unit + ')':22}{cells}")
    return "\n".join(lines)


def plot(traces: list[FlightTrace], path: Path) -> Path:
    """Write the paper-style figure of ``traces`` to ``path`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    groups = by_controller([t for t in traces if not t.failed] or traces)
    figure = Figure(figsize=(5.0 * len(groups), 4.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(groups), squeeze=False, sharey=True)[0]
    for ax, (controller, group) in zip(axes, groups.items(), strict=True):
        _panel(ax, controller, group)
    axes[0].set_ylabel("position (m)")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        figure.savefig(path, dpi=120)
    except OSError as exc:
        raise UserFacingError(f"cannot write {path}: {exc.strerror}") from exc
    return path


def _panel(ax, controller: str, group: list[FlightTrace]) -> None:
    inset = ax.inset_axes([0.55, 0.1, 0.42, 0.45])
    goal_value, axis_name = None, "x"
    for trace in group:
        step = find_step(trace)
        deltas = np.subtract(step.goal, step.origin)
        axis = int(np.argmax(np.abs(deltas)))
        axis_name, goal_value = AXES[axis], step.goal[axis]
        t = trace.time_s - step.start_s
        shown = (t >= -1.0) & (t <= step.end_s - step.start_s + 2.0)
        target, position = trace.column(f"target_{axis_name}"), trace.column(axis_name)
        for where in (ax, inset):
            where.plot(t[shown], target[shown], color="red", linewidth=1.0)
            where.plot(t[shown], position[shown], color="blue", linewidth=0.8, alpha=0.6)
        hold = hold_window(trace, step)
        if hold is not None:
            ax.axvspan(hold[0] - step.start_s, hold[1] - step.start_s, color="0.9", zorder=0)
    if goal_value is not None:
        inset.set_xlim(1.0, 6.0)
        inset.set_ylim(goal_value - 0.03, goal_value + 0.06)
        ax.indicate_inset_zoom(inset, edgecolor="0.4")
    ax.set_title(f"{controller.upper()} ({len(group)} runs)")
    ax.set_xlabel(f"time from the step (s); {axis_name} target red, measured blue")
