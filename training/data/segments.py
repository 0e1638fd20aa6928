"""Where a flight is in the air, where its samples are continuous, and the one scoring window.

**Thrust off (on the ground).** A logged thrust channel says it directly, and so does the ``armed`` flag
of the firmware patch's app-channel stream (armed = thrust command > 0, docs/appchannel-stream.md).
Otherwise: with thrust 0 the firmware resets the rate PID *after* each update (``controller_pid.c``),
so the next tick starts from integ = 0, e_prev = 0 and logs exactly::

    outI = f32(ki * fma(e, dt))       outD = f32(kd * f32(e / dt))

A tick whose logged roll and pitch I and D both equal these one-step-from-zero values was entered from a
reset state, i.e. the tick before it had thrust 0. In flight an integral that equals one step from zero to
the last bit on both axes at once does not happen. Without PID terms, the SNN outputs are the witness: the
deck resets its network when thrust is 0, so its P, I and D are exactly 0 on the ground.

**Lift-off** is the first thrust-on tick that begins a run of at least ``min_airborne_s`` (1 s) of
thrust-on ticks. (These logs hold no altitude; the motors spin up at this tick and the craft leaves the
ground within the next few hundred ms, well before scoring starts.)

**Gaps.** A timestamp step over 3 nominal periods (or a gap recorded by the writer) splits the samples into
segments: the firmware kept running, only the log dropped samples, so any state carried across a gap is
unknown and is re-synced, never bridged.

**Scoring window** (``flight_window``): the network runs from lift-off; the score starts 2 s after lift-off
and stops 0.5 s before the first sample after the score start with |gyro.x| or |gyro.y| > 150 deg/s
(touchdown or crash), |rate setpoint| > 300 deg/s on any axis, or thrust off again (landed), else at the
end of the log. A scored stretch under 5 s is skipped with the reason (and a warning). Gaps inside the
window are listed; the window is not cut.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data.flight import Flight
from training.pid import DEFAULT_RATE_GAINS, F32, PidGains, measured_rates

GAP_PERIODS = 3.0
MIN_AIRBORNE_S = 1.0
SCORE_DELAY_S = 2.0
STOP_MARGIN_S = 0.5
MIN_SCORED_S = 5.0
GYRO_LIMIT_DPS = 150.0
THRUST_CHANNELS = ("controller.cmd_thrust", "stabilizer.thrust")
ARMED_CHANNEL = "armed"  # the app-channel stream's flag: thrust command > 0 this period
SETPOINT_LIMIT_DPS = 300.0


@dataclass(frozen=True)
class Segment:
    start: int  # first index
    stop: int  # one past the last index

    def __len__(self) -> int:
        return self.stop - self.start


def gap_starts(flight: Flight, periods: float = GAP_PERIODS) -> np.ndarray:
    """Indices i > 0 where samples are missing before i: timestamp step > ``periods`` nominal periods, or a
    gap the recorder marked."""
    stamps = np.asarray(flight.timestamp_us, dtype=np.int64)
    limit = periods * 1e6 / flight.rate_hz
    found = set((np.flatnonzero(np.diff(stamps) > limit) + 1).tolist())
    found.update(g for g in flight.gap_before if 0 < g < len(stamps))
    return np.array(sorted(found), dtype=np.int64)


def segments(flight: Flight, periods: float = GAP_PERIODS) -> list[Segment]:
    bounds = [0, *gap_starts(flight, periods).tolist(), flight.n_samples]
    return [Segment(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def entered_from_reset(
    flight: Flight, gains: Mapping[str, PidGains] = DEFAULT_RATE_GAINS
) -> np.ndarray | None:
    """[T] bool: the PID state was zero entering this tick (the tick before had thrust 0). From the logged
    PID terms (computed with ``gains``, the flown firmware's) when present, else None."""
    if not flight.has_pid():
        return None
    error = (flight.setpoint.astype(np.float32) - measured_rates(flight.gyro)).astype(np.float32)
    dt = F32(1.0) / F32(500.0)
    result = np.ones(flight.n_samples, dtype=bool)
    for k, axis in ((0, "roll"), (1, "pitch")):
        one_i = (
            F32(gains[axis].ki) * (error[:, k].astype(np.float64) * float(dt)).astype(np.float32)
        ).astype(np.float32)
        one_d = (F32(gains[axis].kd) * (error[:, k] / dt).astype(np.float32)).astype(np.float32)
        logged_i = flight.raw[f"pid_rate.{axis}_outI"]
        logged_d = flight.raw[f"pid_rate.{axis}_outD"]
        result &= (logged_i == one_i) & (logged_d == one_d)
    return result


def thrust_off(flight: Flight) -> np.ndarray:
    """[T] bool: thrust was 0 at this tick (the firmware reset the PID after it). From a logged thrust
    channel or the stream's armed flag if any; else from the PID terms (the last tick copies its
    predecessor); else from the SNN outputs being exactly 0."""
    for name in THRUST_CHANNELS:
        if name in flight.raw:
            return np.asarray(flight.raw[name]) == 0
    if ARMED_CHANNEL in flight.raw:
        return np.asarray(flight.raw[ARMED_CHANNEL]) == 0
    entered = entered_from_reset(flight)
    if entered is not None:
        off = np.empty_like(entered)
        off[:-1] = entered[1:]
        if len(off):
            off[-1] = off[-2] if len(off) > 1 else entered[-1]
        return off
    if flight.has_snn():
        roll_pitch = np.concatenate([flight.snn_p[:, :2], flight.snn_i[:, :2], flight.snn_d[:, :2]], axis=1)
        return np.all(roll_pitch == 0, axis=1)
    thrust = " or ".join(THRUST_CHANNELS)
    raise UserFacingError(
        f"{flight.name}: cannot tell ground from flight: log a thrust channel ({thrust}), the stream's "
        f"{ARMED_CHANNEL} flag, "
        "the pid_rate.*_out{P,I,D} terms or the snn_pid.* outputs"
    )


def lift_off_index(flight: Flight, min_airborne_s: float = MIN_AIRBORNE_S) -> int | None:
    """First thrust-on tick starting a run of at least ``min_airborne_s`` thrust-on ticks; None if none."""
    on = ~thrust_off(flight)
    need = max(1, int(round(min_airborne_s * flight.rate_hz)))
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for start, stop in zip(starts, stops, strict=True):
        if stop - start >= need:
            return int(start)
    return None


@dataclass(frozen=True)
class FlightWindow:
    run_start: int  # the network runs from here (lift-off)
    score_start: int  # scoring starts here (inclusive)
    score_stop: int  # and stops here (exclusive)
    skipped_reason: str | None  # None: usable
    stop_cause: str = ""  # what ended the window
    gaps: tuple[int, ...] = ()  # gap starts inside [run_start, score_stop)

    @property
    def n_scored(self) -> int:
        return max(0, self.score_stop - self.score_start)

    def to_json(self) -> dict:
        return {
            "run_start": self.run_start,
            "score_start": self.score_start,
            "score_stop": self.score_stop,
            "n_scored": self.n_scored,
            "skipped_reason": self.skipped_reason,
            "stop_cause": self.stop_cause,
            "gaps": list(self.gaps),
        }


def flight_window(flight: Flight) -> FlightWindow:
    """The scoring window (rules in the module docstring), in sample indices."""
    lift_off = lift_off_index(flight)
    if lift_off is None:
        return FlightWindow(0, 0, 0, "no lift-off found (thrust never on for 1 s)", "")
    t = flight.t_s
    score_start = int(np.searchsorted(t, t[lift_off] + SCORE_DELAY_S, side="left"))
    # "Later" means after the score starts: the take-off kick (up to ~200 deg/s within the first second of
    # some SNN flights) must not end the window before it begins.
    after = slice(score_start, flight.n_samples)
    gyro_bad = np.any(np.abs(flight.gyro[after, :2]) > GYRO_LIMIT_DPS, axis=1)
    setpoint_bad = np.any(np.abs(flight.setpoint[after]) > SETPOINT_LIMIT_DPS, axis=1)
    landed = thrust_off(flight)[after]
    causes = [
        ("|gyro| > 150 deg/s", gyro_bad),
        ("|setpoint| > 300 deg/s", setpoint_bad),
        ("thrust off", landed),
    ]
    stop_time, stop_cause = t[-1] + 1.0 / flight.rate_hz, "end of log"
    for cause, mask in causes:
        hits = np.flatnonzero(mask)
        if hits.size and t[score_start + hits[0]] - STOP_MARGIN_S < stop_time:
            stop_time, stop_cause = t[score_start + hits[0]] - STOP_MARGIN_S, cause
    score_stop = (
        int(np.searchsorted(t, stop_time, side="left")) if stop_cause != "end of log" else flight.n_samples
    )
    score_stop = max(score_stop, score_start)
    gaps = tuple(int(g) for g in gap_starts(flight) if lift_off < g < score_stop)
    scored_s = (t[score_stop - 1] - t[score_start]) if score_stop > score_start else 0.0
    reason = None
    if scored_s < MIN_SCORED_S:
        reason = f"scored stretch {scored_s:.2f} s < {MIN_SCORED_S:.0f} s (stopped by {stop_cause})"
        warnings.warn(f"{flight.name}: skipped: {reason}", UserWarning, stacklevel=2)
    return FlightWindow(lift_off, score_start, score_stop, reason, stop_cause, gaps)
