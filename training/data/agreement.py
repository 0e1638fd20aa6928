"""How well the reference PID (``training.pid``) reproduces the logged ``pid_rate.*_out{P,I,D}``.

Replay: the logged setpoints and gyro go through ``rate_pid_terms`` with the firmware's fixed dt = 2 ms.
Two facts of the firmware are restored from the log itself (``training.data.segments``):

- resets: a tick entered from a zero state (thrust 0 before it) gets a reset after its predecessor;
- dropped samples (spacing over 1.75 nominal periods, so single dropped ticks count): at a gap start t0
  the tick's own I and D depend on ticks that were never logged, so t0 is left out of the I and D
  statistics and the state after t0 is re-synced from the log: integ from the logged I (the float32 x
  with f32(ki * x) == outI), e_prev = e(t0).

``resync=False`` replays naively (no resets, no re-sync) to show what those two facts are worth.
Per axis and term: max |difference|, RMS difference, correlation, and the fraction of samples whose
float32 bits are equal.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data.flight import Flight, load_flight
from training.data.segments import entered_from_reset, gap_starts
from training.pid import AXES, DEFAULT_RATE_GAINS, F32, PidGains, PidState, measured_rates, rate_pid_terms

TERMS = ("P", "I", "D")
DROPPED_TICK_PERIODS = 1.75


@dataclass(frozen=True)
class AgreementRow:
    log: str
    axis: str
    term: str
    n: int
    max_abs: float
    rms: float
    correlation: float | None  # None when either side is constant
    frac_exact: float

    def to_json(self) -> dict:
        return dict(self.__dict__)


def integral_from_logged_i(logged_i: float, ki: float) -> float:
    """The float32 integ whose f32(ki * integ) is the logged outI (nearest to outI / ki)."""
    ki32 = F32(ki)
    target = F32(logged_i)
    guess = F32(target / ki32)
    candidates = [guess]
    up = down = guess
    for _ in range(4):
        up, down = np.nextafter(up, F32(np.inf)), np.nextafter(down, F32(-np.inf))
        candidates += [up, down]
    for x in candidates:
        if F32(ki32 * x) == target:
            return float(x)
    return float(guess)


def replay_logged_pid(
    flight: Flight, resync: bool = True, gains: Mapping[str, PidGains] = DEFAULT_RATE_GAINS
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """-> (recomputed terms [T, 3] by 'p', 'i', 'd', mask [T] of ticks excluded from the I/D comparison)."""
    if not flight.has_pid():
        raise UserFacingError(f"{flight.name}: no pid_rate.*_out{{P,I,D}} channels to compare with")
    excluded = np.zeros(flight.n_samples, dtype=bool)
    if not resync:
        return rate_pid_terms(flight.setpoint, flight.gyro, gains=gains), excluded
    entered = entered_from_reset(flight, gains)
    reset_after = np.zeros(flight.n_samples, dtype=bool)
    reset_after[:-1] = entered[1:]
    error = (flight.setpoint.astype(np.float32) - measured_rates(flight.gyro)).astype(np.float32)
    states = {}
    # Every dropped tick matters to the integral, not only the > 3-period gaps that split segments. Spacings
    # reach 1.6 periods by jitter alone (and the integral then matches); one dropped tick gives ~2 periods.
    for t0 in gap_starts(flight, periods=DROPPED_TICK_PERIODS).tolist():
        if entered[t0]:
            continue  # the state entering t0 is zero anyway: nothing unknown
        excluded[t0] = True
        if t0 + 1 < flight.n_samples and not reset_after[t0]:
            states[t0 + 1] = {
                axis: PidState(
                    integ=integral_from_logged_i(flight.raw[f"pid_rate.{axis}_outI"][t0], gains[axis].ki),
                    prev_error=float(error[t0, k]),
                )
                for k, axis in enumerate(AXES)
            }
    terms = rate_pid_terms(flight.setpoint, flight.gyro, gains=gains, reset_mask=reset_after, resync=states)
    return terms, excluded


def _row(name: str, axis: str, term: str, computed: np.ndarray, logged: np.ndarray) -> AgreementRow:
    diff = computed.astype(np.float64) - logged.astype(np.float64)
    correlation = None
    if len(diff) > 1 and np.std(computed) > 0 and np.std(logged) > 0:
        correlation = float(np.corrcoef(computed.astype(np.float64), logged.astype(np.float64))[0, 1])
    return AgreementRow(
        name,
        axis,
        term,
        len(diff),
        float(np.max(np.abs(diff))) if len(diff) else 0.0,
        float(np.sqrt(np.mean(diff**2))) if len(diff) else 0.0,
        correlation,
        float(np.mean(computed == logged)) if len(diff) else 1.0,
    )


def flight_agreement(
    flight: Flight, resync: bool = True, gains: Mapping[str, PidGains] = DEFAULT_RATE_GAINS
) -> list[AgreementRow]:
    terms, excluded = replay_logged_pid(flight, resync, gains)
    rows = []
    for k, axis in enumerate(AXES):
        for term in TERMS:
            logged = flight.raw[f"pid_rate.{axis}_out{term}"]
            computed = terms[term.lower()][:, k]
            keep = np.ones(len(logged), dtype=bool) if term == "P" else ~excluded
            rows.append(_row(flight.name, axis, term, computed[keep], logged[keep]))
    return rows


def pid_agreement(paths: Iterable[str | Path], resync: bool = True) -> list[AgreementRow]:
    """The agreement table over several logs or datasets (UserFacingError on the first unreadable one)."""
    rows = []
    for path in paths:
        rows += flight_agreement(load_flight(path), resync)
    return rows


def format_table(rows: list[AgreementRow]) -> str:
    columns = ("log", 18), ("axis", 5), ("term", 4), ("n", -6), ("max|diff|", -11), ("rms", -11), ("corr", -9)
    header = " ".join(f"{name:{'>' if width < 0 else '<'}{abs(width)}}" for name, width in columns)
    header += " bit-equal"
    lines = [header, "-" * len(header)]
    for r in rows:
        corr = "-" if r.correlation is None else f"{r.correlation:.6f}"
        lines.append(
            f"{r.log:18} {r.axis:5} {r.term:4} {r.n:6d} {r.max_abs:11.4g} {r.rms:11.4g} {corr:>9} "
            f"{100 * r.frac_exact:8.2f}%"
        )
    return "\n".join(lines)
