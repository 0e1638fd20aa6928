"""``Flight``: the arrays training and evaluation work on, from a dataset directory or a usdlog file.

Columns by firmware name: ``controller.{roll,pitch,yaw}Rate`` (setpoint, deg/s), ``gyro.{x,y,z}`` (deg/s,
sensor frame, as logged: the rate loop negates y), ``pid_rate.{axis}_out{P,I,D}`` and
``snn_pid.{axis}rate_{p,i,d}`` (command units; NaN when not logged). ``raw`` keeps every logged column
in its logged dtype, because a bit-exact replay of the deployed network needs the float32 bits.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data.dataset import TIME_CHANNEL, Dataset, open_dataset
from training.data.importer import usdlog_dataset

AXES = ("roll", "pitch", "yaw")
SETPOINT_CHANNELS = ("controller.rollRate", "controller.pitchRate", "controller.yawRate")
GYRO_CHANNELS = ("gyro.x", "gyro.y", "gyro.z")
TRAINING_RATE_HZ = 500.0
TRAINING_RATE_TOLERANCE = 0.05


def pid_channels(term: str) -> tuple[str, str, str]:
    return tuple(f"pid_rate.{a}_out{term.upper()}" for a in AXES)


def snn_channels(term: str) -> tuple[str, str, str]:
    return tuple(f"snn_pid.{a}rate_{term.lower()}" for a in AXES)


@dataclass(frozen=True, eq=False)
class Flight:
    t_s: np.ndarray = field(repr=False)  # [T] seconds since the first sample
    setpoint: np.ndarray = field(repr=False)  # [T, 3] deg/s
    gyro: np.ndarray = field(repr=False)  # [T, 3] deg/s, sensor frame
    pid_p: np.ndarray = field(repr=False)  # [T, 3]
    pid_i: np.ndarray = field(repr=False)
    pid_d: np.ndarray = field(repr=False)
    snn_p: np.ndarray = field(repr=False)
    snn_i: np.ndarray = field(repr=False)
    snn_d: np.ndarray = field(repr=False)
    rate_hz: float
    synchronous: bool
    source: Path | None
    name: str
    raw: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    gap_before: tuple[int, ...] = ()  # sample indices preceded by a recorded gap (dataset mark_gap)

    @property
    def n_samples(self) -> int:
        return len(self.t_s)

    @property
    def timestamp_us(self) -> np.ndarray:
        return self.raw[TIME_CHANNEL]

    def has_pid(self) -> bool:
        return not np.isnan(self.pid_p).all()

    def has_snn(self) -> bool:
        return not np.isnan(self.snn_p).all()

    def slice(self, start: int, stop: int) -> Flight:
        """Samples [start, stop) as a Flight (t_s keeps its origin)."""
        arrays = {
            k: getattr(self, k)[start:stop]
            for k in ("t_s", "setpoint", "gyro", "pid_p", "pid_i", "pid_d", "snn_p", "snn_i", "snn_d")
        }
        gaps = tuple(g - start for g in self.gap_before if start < g < stop)
        raw = {k: v[start:stop] for k, v in self.raw.items()}
        return Flight(
            **arrays,
            rate_hz=self.rate_hz,
            synchronous=self.synchronous,
            source=self.source,
            name=self.name,
            raw=raw,
            gap_before=gaps,
        )


def _stack(columns: dict[str, np.ndarray], names, n: int, required: bool, where: str) -> np.ndarray:
    missing = [c for c in names if c not in columns]
    if missing and required:
        raise UserFacingError(f"{where}: lacks the channels {missing} that a flight needs")
    return np.stack(
        [columns[c].astype(np.float64) if c in columns else np.full(n, np.nan) for c in names], axis=1
    )


def flight_from_dataset(dataset: Dataset, source: Path | None = None) -> Flight:
    columns = dataset.columns()
    where = str(source or dataset.path or dataset.name)
    n = dataset.n_samples
    stamps = columns[TIME_CHANNEL].astype(np.int64)
    return Flight(
        t_s=(stamps - stamps[0]) * 1e-6 if n else np.empty(0),
        setpoint=_stack(columns, SETPOINT_CHANNELS, n, True, where),
        gyro=_stack(columns, GYRO_CHANNELS, n, True, where),
        pid_p=_stack(columns, pid_channels("P"), n, False, where),
        pid_i=_stack(columns, pid_channels("I"), n, False, where),
        pid_d=_stack(columns, pid_channels("D"), n, False, where),
        snn_p=_stack(columns, snn_channels("p"), n, False, where),
        snn_i=_stack(columns, snn_channels("i"), n, False, where),
        snn_d=_stack(columns, snn_channels("d"), n, False, where),
        rate_hz=dataset.rate_hz,
        synchronous=dataset.synchronous,
        source=source or dataset.path,
        name=dataset.name,
        raw=columns,
        gap_before=tuple(g.before_sample for g in dataset.gaps),
    )


def load_flight(path: str | Path, strict: bool = True) -> Flight:
    """A dataset directory, or a usdlog file read through the same import in memory."""
    path = Path(path)
    if path.is_dir():
        return flight_from_dataset(open_dataset(path), path)
    if not path.exists() and not path.is_symlink():
        raise UserFacingError(f"{path}: no such file or dataset directory")
    return flight_from_dataset(usdlog_dataset(path, strict=strict), path)  # refuses FIFOs, devices, loops


def measured_rate_hz(flight_or_dataset) -> float:
    """1 / median timestamp spacing of the data itself (0 when there are fewer than two samples)."""
    if isinstance(flight_or_dataset, Flight):
        stamps = flight_or_dataset.timestamp_us
    else:
        stamps = flight_or_dataset.columns()[TIME_CHANNEL]
    if len(stamps) < 2:
        return 0.0
    median = float(np.median(np.diff(np.asarray(stamps, dtype=np.int64))))
    return 1e6 / median if median > 0 else 0.0


def require_training_grade(flight_or_dataset) -> None:
    """Refuse data the network cannot be trained or scored on: not ~500 Hz or not synchronous."""
    what = flight_or_dataset.name
    rates = {"declared": float(flight_or_dataset.rate_hz), "measured": measured_rate_hz(flight_or_dataset)}
    usable = (
        "Record at 500 Hz instead: the µSD card deck (fixedFrequency 500 Hz, `groundstation import-usd`) or "
        "the firmware patch's 500 Hz app-channel stream; cflib log blocks top out at 100 Hz and are not "
        "synchronous with the control loop."
    )
    low, high = (
        TRAINING_RATE_HZ * (1 - TRAINING_RATE_TOLERANCE),
        TRAINING_RATE_HZ * (1 + TRAINING_RATE_TOLERANCE),
    )
    for kind, rate in rates.items():
        if not low <= rate <= high:
            raise UserFacingError(
                f"{what}: {kind} rate {rate:.1f} Hz is not 500 Hz ±5 %: the network's neuron decays and "
                "its integral are per 2 ms control step, so data at another rate would train different "
                "dynamics. " + usable
            )
    if not flight_or_dataset.synchronous:
        raise UserFacingError(
            f"{what}: channels are not synchronous: setpoint, gyro and PID terms must come from the same "
            "control tick for the targets to match the inputs. " + usable
        )
