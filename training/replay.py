"""Open-loop replay of a flight log through a model, written as the golden-trace CSV.

Every record of the log is one control step, from the first record on, on a fresh state, armed at every
step (no segmentation, no take-off alignment). The inputs are the logged f32 values bit for bit: setpoint
``controller.{roll,pitch,yaw}Rate``, measured ``(gyro.x, −gyro.y, gyro.z)`` (the negation is exact).

CSV (``../shared/data/tinysnn/GOLDEN.md`` §8)::

    step,timestamp_ms,gyro_x,gyro_y,roll_rate_sp,pitch_rate_sp,roll_p,roll_i,roll_d,pitch_p,pitch_i,pitch_d

and, when the model runs yaw and the log has it, ``gyro_z,yaw_rate_sp,yaw_p,yaw_i,yaw_d`` appended;
floats as C ``%.9g`` of the f32 value (so they parse back to the same bits), ``timestamp_ms`` the log's
µs timestamp ÷ 1000 with exactly 3 decimals. The internal trace (one axis, the first steps) has
``step,timestamp_ms,enc_p,enc_i,enc_d,hid_p,hid_i,hid_d,li_p,li_i,li_d`` with spikes as 0/1 strings.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.models import ResolvedModel, write_bytes_atomic
from training.snn.params import AXES, TERMS

F32 = np.float32
SETPOINT_COLUMNS = ("controller.rollRate", "controller.pitchRate", "controller.yawRate")
GYRO_COLUMNS = ("gyro.x", "gyro.y", "gyro.z")
TERM_HEADER = [f"{axis}_{term}" for axis in AXES[:2] for term in TERMS]
HEADER = ["step", "timestamp_ms", "gyro_x", "gyro_y", "roll_rate_sp", "pitch_rate_sp", *TERM_HEADER]
YAW_HEADER = ["gyro_z", "yaw_rate_sp", "yaw_p", "yaw_i", "yaw_d"]
INTERNAL_HEADER = ["step", "timestamp_ms"] + [f"{k}_{t}" for k in ("enc", "hid", "li") for t in TERMS]


@dataclass(frozen=True)
class ReplayInputs:
    """A log's records as the network sees them."""

    source: Path
    timestamp_us: np.ndarray  # [T] int64
    gyro: np.ndarray  # [T, 3] f32, sensor frame, as logged
    setpoint: np.ndarray  # [T, 3] f32
    has_yaw: bool

    @property
    def measured(self) -> np.ndarray:
        """(gyro.x, −gyro.y, gyro.z): the rate loop's measurement."""
        return np.stack([self.gyro[:, 0], -self.gyro[:, 1], self.gyro[:, 2]], axis=1)


def load_replay_inputs(path: str | Path) -> ReplayInputs:
    """The logged f32 columns of a usdlog (or dataset) at ``path``; yaw is zero when not logged."""
    from training.data.flight import load_flight

    path = Path(path)
    raw = load_flight(path).raw
    needed = ["timestamp_us", *GYRO_COLUMNS[:2], *SETPOINT_COLUMNS[:2]]
    missing = [name for name in needed if name not in raw]
    if missing:
        raise UserFacingError(f"{path}: cannot replay: the log has no {', '.join(missing)}")
    n = len(raw["timestamp_us"])
    has_yaw = all(name in raw for name in (GYRO_COLUMNS[2], SETPOINT_COLUMNS[2]))

    def column(name: str) -> np.ndarray:
        if name not in raw:
            return np.zeros(n, dtype=F32)
        values = np.asarray(raw[name])
        if values.dtype != F32:
            raise UserFacingError(
                f"{path}: {name} is logged as {values.dtype}, a replay needs float32 values"
            )
        return values

    return ReplayInputs(
        source=path,
        timestamp_us=np.asarray(raw["timestamp_us"], dtype=np.int64),
        gyro=np.stack([column(c) for c in GYRO_COLUMNS], axis=1),
        setpoint=np.stack([column(c) for c in SETPOINT_COLUMNS], axis=1),
        has_yaw=has_yaw,
    )


def format_f32(values: np.ndarray) -> list[str]:
    """C ``%.9g`` of each f32 value (Python's format spec .9g is the same)."""
    return [f"{v:.9g}" for v in np.asarray(values, dtype=F32).astype(np.float64).tolist()]


def format_timestamps_ms(timestamp_us: np.ndarray) -> list[str]:
    """µs -> ms with exactly 3 decimals, computed on integers (no rounding can creep in)."""
    out = []
    for us in np.asarray(timestamp_us, dtype=np.int64).tolist():
        sign = "-" if us < 0 else ""
        whole, frac = divmod(abs(us), 1000)
        out.append(f"{sign}{whole}.{frac:03d}")
    return out


def replay_terms(model: ResolvedModel, inputs: ReplayInputs) -> np.ndarray:
    """Terms [T, 3, 3] of the model on every record, armed throughout."""
    if model.params is not None and model.params.axis_mask & 0b100 and not inputs.has_yaw:
        raise UserFacingError(f"{inputs.source}: the model runs yaw but the log has no gyro.z / yawRate")
    armed = np.ones(len(inputs.timestamp_us), dtype=bool)
    return model.run_open_loop(inputs.setpoint, inputs.measured, armed)


def replay_csv_text(inputs: ReplayInputs, terms: np.ndarray, with_yaw: bool = False) -> str:
    """The golden-trace CSV; ``with_yaw`` appends ``gyro_z,yaw_rate_sp,yaw_p,yaw_i,yaw_d``."""
    header = HEADER + (YAW_HEADER if with_yaw else [])
    columns = [
        [str(i) for i in range(len(inputs.timestamp_us))],
        format_timestamps_ms(inputs.timestamp_us),
        format_f32(inputs.gyro[:, 0]),
        format_f32(inputs.gyro[:, 1]),
        format_f32(inputs.setpoint[:, 0]),
        format_f32(inputs.setpoint[:, 1]),
    ]
    columns += [format_f32(terms[:, axis, term]) for axis in range(2) for term in range(3)]
    if with_yaw:
        columns += [format_f32(inputs.gyro[:, 2]), format_f32(inputs.setpoint[:, 2])]
        columns += [format_f32(terms[:, 2, term]) for term in range(3)]
    lines = [",".join(header)] + [",".join(row) for row in zip(*columns, strict=True)]
    return "\n".join(lines) + "\n"


def runs_yaw(model: ResolvedModel) -> bool:
    """The PID always runs yaw; a spiking model when its axis mask says so."""
    return model.params is None or bool(model.params.axis_mask & 0b100)


def internal_csv_text(model: ResolvedModel, inputs: ReplayInputs, axis: int = 0, n_steps: int = 200) -> str:
    """The internal trace of one axis for the first ``n_steps`` records (SNN models only)."""
    from training.snn.reference import ReferenceNetwork

    if model.params is None:
        raise UserFacingError(f"{model.spec}: an internal trace needs a spiking model, not the PID")
    if not model.params.axis_mask >> axis & 1:
        raise UserFacingError(f"{model.spec}: axis {AXES[axis]} does not run in this model")
    n = min(n_steps, len(inputs.timestamp_us))
    trace = ReferenceNetwork(model.params).run(
        inputs.setpoint[:n], inputs.measured[:n], np.ones(n, dtype=bool), keep_spikes=True
    )
    columns = [[str(i) for i in range(n)], format_timestamps_ms(inputs.timestamp_us[:n])]
    for which in ("enc", "hid"):
        for term in range(3):
            bits = trace.spikes(which, axis, term)
            columns.append(["".join("1" if b else "0" for b in row) for row in bits.tolist()])
    columns += [format_f32(trace.li[:, axis, term]) for term in range(3)]
    lines = [",".join(INTERNAL_HEADER)] + [",".join(row) for row in zip(*columns, strict=True)]
    return "\n".join(lines) + "\n"


def write_text_atomic(path: str | Path, text: str) -> None:
    """``text`` (UTF-8, ``\\n`` line ends) to ``path``, complete or not at all."""
    write_bytes_atomic(path, text.encode())
