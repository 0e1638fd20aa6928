"""Training windows cut from flights: what BPTT runs on.

A flight contributes the samples from lift-off (``run_start``) to the end of its scoring window
(``training.data.segments.flight_window``). A training window is ``warmup`` steps followed by ``window``
steps::

    [start − warmup, start)   warm-up: run from a zero state, no gradient, no loss (the state is carried)
    [start, start + window)   BPTT: loss against the PID's P, I and D terms

The terms are the logged ``pid_rate.*_out{P,I,D}``; a flight that logged none (the firmware patch's
500 Hz app-channel stream) gets them recomputed by the reference PID from its setpoints and gyro
(``recomputed_pid_terms``).

with ``start`` on a grid of ``stride`` steps, the warm-up at or after lift-off, the loss steps inside the
scoring window and no logged gap anywhere in the window (state is never bridged across a gap). Batches draw
windows uniformly over every candidate of every training flight, so windows of one batch come from
different flights.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from neurocf_common.errors import UserFacingError
from training.data.segments import thrust_off
from training.pid import measured_rates, rate_pid_terms

TERM_FIELDS = ("pid_p", "pid_i", "pid_d")


@dataclass(frozen=True, eq=False)
class FlightSeries:
    """One flight's network inputs and targets for the trained axes, float32."""

    name: str
    source: Path | None
    setpoint: np.ndarray  # [T, A] deg/s
    measured: np.ndarray  # [T, A] deg/s, the rate loop's convention (pitch = −gyro.y)
    target: np.ndarray  # [T, A, 3] PID P, I, D (command units)
    run_start: int
    score_start: int
    score_stop: int
    gaps: tuple[int, ...] = ()

    @property
    def n_scored(self) -> int:
        return self.score_stop - self.score_start


def flight_series(flight, axes: tuple[int, ...], window) -> FlightSeries:
    """The series of ``flight`` (a ``training.data.Flight``) with its ``FlightWindow``.

    Raises UserFacingError when the flight has no PID terms to learn from or its window is unusable."""
    if window.skipped_reason:
        raise UserFacingError(f"{flight.name}: not usable for training: {window.skipped_reason}")
    span = slice(window.run_start, window.score_stop)
    target = np.stack([getattr(flight, f)[:, list(axes)] for f in TERM_FIELDS], axis=-1)
    if not flight.has_pid():
        target = recomputed_pid_terms(flight, window)[:, list(axes)]
    if not np.all(np.isfinite(target[span])):
        raise UserFacingError(
            f"{flight.name}: the PID terms (pid_rate.*_outP/I/D) are missing or not finite in the flight; "
            "training needs them as targets"
        )
    measured = measured_rates(flight.gyro)[:, list(axes)]
    setpoint = flight.setpoint[:, list(axes)].astype(np.float32)
    if not (np.all(np.isfinite(setpoint[span])) and np.all(np.isfinite(measured[span]))):
        raise UserFacingError(f"{flight.name}: setpoint or gyro has non-finite values inside the flight")
    return FlightSeries(
        name=flight.name,
        source=flight.source,
        setpoint=setpoint,
        measured=measured.astype(np.float32),
        target=target.astype(np.float32),
        run_start=window.run_start,
        score_start=window.score_start,
        score_stop=window.score_stop,
        gaps=tuple(window.gaps),
    )


def recomputed_pid_terms(flight, window) -> np.ndarray:
    """[T, 3, 3] P, I, D of the reference rate PID over a flight that logged no terms (the patch's 500 Hz
    stream, docs/appchannel-stream.md "Why the terms are not in the stream"): ``rate_pid_terms`` of the
    logged setpoints and gyro, reset after every thrust-off tick as the firmware does. Exact only while
    the samples are unbroken since the last reset, so a gap between lift-off and the end of the scoring
    window is refused."""
    if window.gaps:
        raise UserFacingError(
            f"{flight.name}: no PID terms are logged, and recomputing them from the setpoints and gyro needs "
            f"the samples unbroken from lift-off, but samples are missing before sample {window.gaps[0]}; "
            "record again (or cut the flight at the gap)"
        )
    terms = rate_pid_terms(flight.setpoint, flight.gyro, reset_mask=thrust_off(flight))
    return np.stack([terms["p"], terms["i"], terms["d"]], axis=-1)


def window_starts(series: FlightSeries, window: int, warmup: int, stride: int) -> np.ndarray:
    """Every admissible loss-region start of ``series`` (module docstring)."""
    first = max(series.run_start + warmup, series.score_start)
    last = series.score_stop - window
    if last < first:
        return np.empty(0, dtype=np.int64)
    starts = np.arange(first, last + 1, stride, dtype=np.int64)
    for gap in series.gaps:
        starts = starts[~((starts - warmup < gap) & (gap < starts + window))]
    return starts


@dataclass(frozen=True)
class Batch:
    warm_setpoint: torch.Tensor  # [W, B, A]
    warm_measured: torch.Tensor
    setpoint: torch.Tensor  # [L, B, A]
    measured: torch.Tensor
    target: torch.Tensor  # [L, B, A, 3]

    def to(self, device: torch.device) -> Batch:
        return Batch(
            *(
                getattr(self, f).to(device)
                for f in ("warm_setpoint", "warm_measured", "setpoint", "measured", "target")
            )
        )


class WindowSampler:
    """Random batches of windows over several flights (a thin holder of the candidate list)."""

    def __init__(self, flights: list[FlightSeries], window: int, warmup: int, stride: int) -> None:
        self.flights, self.window, self.warmup = flights, window, warmup
        candidates = [
            (index, int(start))
            for index, series in enumerate(flights)
            for start in window_starts(series, window, warmup, stride)
        ]
        if not candidates:
            names = ", ".join(s.name for s in flights) or "none"
            raise UserFacingError(
                f"no training window of {warmup} + {window} steps fits in the training flights ({names}); "
                "use shorter windows (window_steps, warmup_steps) or longer flights"
            )
        self.candidates = np.array(candidates, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.candidates)

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        picks = torch.randint(len(self.candidates), (batch_size,), generator=generator).numpy()
        return self.batch(self.candidates[picks])

    def batch(self, chosen: np.ndarray) -> Batch:
        warm_sp, warm_me, sp, me, tg = [], [], [], [], []
        for index, start in chosen:
            s = self.flights[index]
            warm = slice(start - self.warmup, start)
            loss = slice(start, start + self.window)
            warm_sp.append(s.setpoint[warm])
            warm_me.append(s.measured[warm])
            sp.append(s.setpoint[loss])
            me.append(s.measured[loss])
            tg.append(s.target[loss])

        def stacked(items):
            return torch.from_numpy(np.stack(items, axis=1))

        return Batch(stacked(warm_sp), stacked(warm_me), stacked(sp), stacked(me), stacked(tg))


def split_by_flight(
    flights: list, val_fraction: float, val_names: tuple[str, ...], generator: torch.Generator
) -> tuple[list, list]:
    """(training, validation) lists of flights; never splits a flight. ``val_names`` (flight names or file
    names) choose the validation flights; otherwise ⌈fraction·n⌉ flights are drawn with ``generator``."""
    if len(flights) < 2:
        raise UserFacingError(
            f"training needs at least 2 usable flights (one held out for validation), got {len(flights)}"
        )
    if val_names:

        def matches(f) -> bool:
            return f.name in val_names or (f.source is not None and Path(f.source).name in val_names)

        val = [f for f in flights if matches(f)]
        if not val or len(val) == len(flights):
            raise UserFacingError(
                f"val_flights {list(val_names)} must name some but not all of the flights "
                f"({', '.join(f.name for f in flights)})"
            )
    else:
        n_val = max(1, min(len(flights) - 1, int(np.ceil(val_fraction * len(flights)))))
        order = torch.randperm(len(flights), generator=generator).tolist()
        val = [flights[i] for i in sorted(order[:n_val])]
    val_ids = {id(f) for f in val}
    return [f for f in flights if id(f) not in val_ids], val


@dataclass(frozen=True)
class StreamBatch:
    setpoint: torch.Tensor  # [L, B, A]
    measured: torch.Tensor
    target: torch.Tensor  # [L, B, A, 3]
    scored: torch.Tensor  # [L, B] bool: the loss counts here (inside the flight's scoring window)
    restarted: torch.Tensor  # [B] bool: this stream began a new flight, so its state starts from zero

    def to(self, device: torch.device) -> StreamBatch:
        return StreamBatch(*(getattr(self, f).to(device) for f in StreamBatch.__dataclass_fields__))


class StreamSampler:
    """Truncated BPTT over whole flights: ``batch_size`` streams, each walking one flight from lift-off in
    consecutive windows of ``window`` steps, the network state carried from window to window.

    A stream that reaches the end of its flight's scoring window restarts on a flight drawn with the
    generator, from lift-off, with a zero state. The steps between lift-off and the scoring window run
    without loss (the warm-up of every flight), so the state the loss sees always has the whole flight's
    history, as the PID's integral has. Logged gaps are bridged (the state is carried over them).
    """

    def __init__(self, flights: list[FlightSeries], window: int, batch_size: int, generator: torch.Generator):
        usable = [f for f in flights if f.score_stop - f.run_start >= window]
        if not usable:
            raise UserFacingError(f"no training flight is longer than one window of {window} steps")
        self.flights, self.window, self.generator = usable, window, generator
        self.slots = [self._new_stream() for _ in range(batch_size)]

    def _new_stream(self) -> list[int]:
        index = int(torch.randint(len(self.flights), (1,), generator=self.generator))
        return [index, self.flights[index].run_start]

    def next_batch(self) -> StreamBatch:
        restarted = []
        parts: list[tuple[np.ndarray, ...]] = []
        for slot in self.slots:
            flight = self.flights[slot[0]]
            fresh = slot[1] == flight.run_start
            if slot[1] + self.window > flight.score_stop:
                slot[:] = self._new_stream()
                flight, fresh = self.flights[slot[0]], True
            span = slice(slot[1], slot[1] + self.window)
            steps = np.arange(span.start, span.stop)
            parts.append(
                (
                    flight.setpoint[span],
                    flight.measured[span],
                    flight.target[span],
                    steps >= flight.score_start,
                )
            )
            restarted.append(fresh)
            slot[1] += self.window

        def stacked(k: int) -> torch.Tensor:
            return torch.from_numpy(np.stack([p[k] for p in parts], axis=1))

        return StreamBatch(stacked(0), stacked(1), stacked(2), stacked(3), torch.tensor(restarted))
