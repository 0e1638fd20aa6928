"""Open-loop evaluation of a model on logged flights.

The logged rate setpoints and gyro go in; the logged ``pid_rate.*_out{P,I,D}`` are the targets. Which
samples count is defined once, by ``training.data.segments.flight_window`` (see docs/evaluation.md): the
model runs from lift-off on a fresh state, scoring starts 2 s after lift-off and stops 0.5 s before
touchdown or a crash; short flights are skipped with a warning. Scores are pooled over all flights per
axis and term (P, I, D, D in the control band, and the sum), see ``training.metrics``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data import flight_window, load_flight
from training.metrics import band_limit, score_term
from training.pid import measured_rates

AXES = ("roll", "pitch", "yaw")
TERMS = ("p", "i", "d")


@dataclass
class FlightUsed:
    name: str
    samples: int
    run_start: int
    score_start: int
    score_stop: int
    skipped: str | None = None


@dataclass
class EvaluationReport:
    model: str
    scores: dict[str, dict[str, dict]]  # axis -> term -> TermScore dict
    samples: int
    flights: list[FlightUsed] = field(default_factory=list)

    def as_json(self) -> dict:
        out: dict = {axis: self.scores[axis] for axis in AXES if axis in self.scores}
        out["samples"] = self.samples
        out["model"] = self.model
        out["flights"] = [vars(f) for f in self.flights]
        return out


@dataclass
class FlightRun:
    """One scored flight: the model's terms and the logged targets [T, 3 axes, 3 terms] from lift-off to
    the end of the scoring window; ``lo:hi`` is the scored part."""

    name: str
    rate_hz: float
    terms: np.ndarray
    targets: np.ndarray
    lo: int
    hi: int


def run_flights(
    model, paths: Sequence[str | Path], warn: Callable[[str], None] = lambda msg: None
) -> tuple[list[FlightRun], list[FlightUsed]]:
    """Run ``model`` open loop on every usable flight at ``paths`` (the samples rule of the module)."""
    runs: list[FlightRun] = []
    used: list[FlightUsed] = []
    for path in paths:
        try:
            flight = load_flight(path)
        except UserFacingError as exc:  # one unreadable log must not hide the others' figures
            warn(f"{path}: not scored ({exc})")
            used.append(FlightUsed(str(path), 0, 0, 0, 0, f"unreadable: {exc}"))
            continue
        window = flight_window(flight)
        if window.skipped_reason:
            warn(f"{flight.name}: skipped ({window.skipped_reason})")
            used.append(
                FlightUsed(
                    flight.name,
                    0,
                    window.run_start,
                    window.score_start,
                    window.score_stop,
                    window.skipped_reason,
                )
            )
            continue
        run = slice(window.run_start, window.score_stop)
        setpoint = flight.setpoint[run]
        measured = measured_rates(flight.gyro[run])
        armed = np.ones(len(setpoint), dtype=bool)
        terms = np.asarray(model.run_open_loop(setpoint, measured, armed), dtype=np.float64)  # [T, 3, 3]
        targets = np.stack([flight.pid_p[run], flight.pid_i[run], flight.pid_d[run]], axis=2)
        lo = window.score_start - window.run_start
        hi = window.score_stop - window.run_start
        runs.append(FlightRun(flight.name, flight.rate_hz, terms, targets, lo, hi))
        used.append(FlightUsed(flight.name, hi - lo, window.run_start, window.score_start, window.score_stop))
    return runs, used


def evaluate(
    model,
    paths: Sequence[str | Path],
    max_lag: int = 50,
    warn: Callable[[str], None] = lambda msg: None,
) -> EvaluationReport:
    """Score ``model`` (see ``training.models.resolve_model``) on the flights at ``paths``."""
    per_term: dict[tuple[int, str], list[tuple[np.ndarray, np.ndarray]]] = {}
    runs, used = run_flights(model, paths, warn)
    total = 0
    for fr in runs:
        terms, targets, lo, hi = fr.terms, fr.targets, fr.lo, fr.hi
        for axis in range(3):
            if np.all(np.isnan(targets[:, axis, 0])):
                continue
            for t_index, term in enumerate(TERMS):
                per_term.setdefault((axis, term), []).append(
                    (terms[lo:hi, axis, t_index], targets[lo:hi, axis, t_index])
                )
            pred_d = band_limit(terms[:, axis, 2], fr.rate_hz)
            target_d = band_limit(targets[:, axis, 2], fr.rate_hz)
            per_term.setdefault((axis, "d_band"), []).append((pred_d[lo:hi], target_d[lo:hi]))
            per_term.setdefault((axis, "sum"), []).append(
                (terms[lo:hi, axis].sum(axis=1), targets[lo:hi, axis].sum(axis=1))
            )
        total += hi - lo

    scores: dict[str, dict[str, dict]] = {}
    for (axis, term), segments in per_term.items():
        scores.setdefault(AXES[axis], {})[term] = score_term(segments, max_lag).as_dict()
    return EvaluationReport(
        model=getattr(model, "name", str(model)), scores=scores, samples=total, flights=used
    )


SUM_SUBSTITUTIONS = {
    "model": "P̂ + Î + D̂, the evaluation's sum",
    "p_exact": "P + Î + D̂",
    "i_exact": "P̂ + I + D̂",
    "d_band_exact": "P̂ + Î + band(D)",
    "p_i_exact": "P + I + D̂",
    "no_d": "P̂ + Î",
    "ceiling": "P + I + band(D): exact P and I, D in the control band",
}


def sum_budget(runs: Sequence[FlightRun]) -> dict[str, dict[str, float]]:
    """Where the sum's r is lost: per axis, the pooled r against the target's P + I + D (raw D) of the sum
    with some terms replaced by their targets (``SUM_SUBSTITUTIONS``; hats are the model's terms, band(·)
    the ``d_band`` filter). A diagnosis only: the scored figure is ``evaluate``'s ``sum``."""
    budget: dict[str, dict[str, float]] = {}
    for axis in range(3):
        pooled: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {k: [] for k in SUM_SUBSTITUTIONS}
        for fr in runs:
            if np.all(np.isnan(fr.targets[:, axis, 0])):
                continue
            p_hat, i_hat, d_hat = (fr.terms[:, axis, k] for k in range(3))
            p, i, d = (fr.targets[:, axis, k] for k in range(3))
            d_band = band_limit(d, fr.rate_hz)
            sums = {
                "model": p_hat + i_hat + d_hat,
                "p_exact": p + i_hat + d_hat,
                "i_exact": p_hat + i + d_hat,
                "d_band_exact": p_hat + i_hat + d_band,
                "p_i_exact": p + i + d_hat,
                "no_d": p_hat + i_hat,
                "ceiling": p + i + d_band,
            }
            target = (p + i + d)[fr.lo : fr.hi]
            for key, value in sums.items():
                pooled[key].append((value[fr.lo : fr.hi], target))
        if pooled["model"]:
            budget[AXES[axis]] = {k: score_term(v, max_lag=0).r for k, v in pooled.items()}
    return budget


def format_table(report: EvaluationReport) -> str:
    lines = [f"model: {report.model}   scored samples: {report.samples}"]
    for flight in report.flights:
        if flight.skipped:
            lines.append(f"  {flight.name}: skipped ({flight.skipped})")
        else:
            lines.append(
                f"  {flight.name}: run from {flight.run_start}, "
                f"scored {flight.score_start}..{flight.score_stop} ({flight.samples} samples)"
            )
    lines.append(f"{'axis':6} {'term':7} {'r':>7} {'nmse':>9} {'lag':>4} {'gain':>7}")
    for axis in AXES:
        for term in ("p", "i", "d", "d_band", "sum"):
            s = report.scores.get(axis, {}).get(term)
            if s is None:
                continue
            if s["r"] is None or not np.isfinite(s["r"]):  # constant output or target: nothing to score
                lines.append(f"{axis:6} {term:7} {'not run (constant output)':>30}")
                continue
            nmse, gain = (
                f"{v:{w}.3f}" if v is not None else f"{'-':>{w}}" for v, w in ((s["nmse"], 9), (s["gain"], 7))
            )
            lines.append(f"{axis:6} {term:7} {s['r']:7.3f} {nmse} {s['lag']:4d} {gain}")
    return "\n".join(lines)
