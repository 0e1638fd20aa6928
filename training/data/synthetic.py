"""Synthetic 500 Hz flights, so training works with no real data.

Setpoints (deg/s, per axis, deterministic for a seed; roll and pitch within +-60, yaw within +-30):

- ``noise``: white Gaussian noise band-limited to ``[0.1, 4]`` Hz in the frequency domain, 20 deg/s RMS;
- ``chirp``: logarithmic sweep 0.2 -> 8 Hz, amplitude 30 deg/s, random phase per axis;
- ``steps``: piecewise constant, holds of 0.3-1.5 s, levels uniform in +-45 deg/s, smoothed by a 50 ms
  first-order lag (the attitude loop never jumps the rate setpoint: real logs move < 4 deg/s per tick);
- ``mixed``: 0.6 * noise + 0.4 * chirp + 0.5 * steps, clipped to the limits.

Measured rate (a plausible closed-loop gyro): a first-order lag toward the setpoint plus a slow
disturbance, plus motor vibration (three tones between 60 and 200 Hz) and white sensor noise::

    y[k+1] = y[k] + (dt / tau) * (sp[k] + w[k] - y[k]),   tau ~ U(30, 60) ms
    w      = random walk minus its 1 s moving average, 4 deg/s RMS     (gusts, imbalance)
    gyro   = y + sum_j A_j sin(2 pi f_j t + phi_j) + N(0, sigma^2),   A_j ~ U(0.1, 0.4), sigma ~ U(0.1, 0.3)

The noise levels are those of the real logs after the firmware's gyro low-pass: tick-to-tick error changes
of ~0.5 deg/s RMS, i.e. D terms of a few hundred command units, as in hover.
The flight starts with ``ground_s`` (1 s) on the ground: setpoint 0, sensor noise only, thrust 0, so the
reference PID is reset after every tick as the firmware does. Setpoint and gyro are rounded to float32
(the logged type) and the P/I/D targets are ``training.pid.rate_pid_terms`` of exactly those values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from training.data.dataset import dataset_in_memory, write_dataset
from training.data.flight import GYRO_CHANNELS, SETPOINT_CHANNELS, Flight, flight_from_dataset, pid_channels
from training.pid import rate_pid_terms

RATE_HZ = 500.0
KINDS = ("noise", "chirp", "steps", "mixed")
LIMITS_DPS = np.array([60.0, 60.0, 30.0])
GROUND_S = 1.0
# Ceilings: a flight of an hour is 1.8 M rows (about 120 MiB as columns while it is generated), far more
# than any battery flies; more flights than this is a typo, not a training set.
MAX_DURATION_S = 3600.0
MAX_FLIGHTS = 10_000
CHANNELS = 16  # timestamp_us (int64) and 15 float32 columns: setpoints, gyro, P, I, D per axis
ROW_BYTES = 8 + 15 * 4


def check_duration(duration_s: object, ground_s: float = GROUND_S) -> float:
    """A synthetic flight's length in seconds: a finite number above the time on the ground, at most
    ``MAX_DURATION_S``; anything else is refused in one line."""
    if isinstance(duration_s, bool) or not isinstance(duration_s, int | float | np.integer | np.floating):
        raise UserFacingError(f"synthetic duration {duration_s!r} is not a number of seconds")
    duration = float(duration_s)
    if not (math.isfinite(duration) and ground_s < duration <= MAX_DURATION_S):
        raise UserFacingError(
            f"synthetic duration {duration_s!r} s: must be over the {ground_s:g} s on the ground and at most "
            f"{MAX_DURATION_S:g} s"
        )
    return duration


def dataset_bytes(duration_s: float) -> int:
    """About what one synthetic flight takes on disk (rows plus chunk headers and the manifest)."""
    rows = int(round(duration_s * RATE_HZ))
    return rows * ROW_BYTES + (rows // 250 + 1) * 28 + 8192


def _band_limited_noise(
    rng: np.random.Generator, n: int, low_hz: float, high_hz: float, rms: float
) -> np.ndarray:
    spectrum = np.fft.rfft(rng.standard_normal(n))
    freqs = np.fft.rfftfreq(n, d=1.0 / RATE_HZ)
    spectrum[(freqs < low_hz) | (freqs > high_hz)] = 0.0
    signal = np.fft.irfft(spectrum, n)
    spread = signal.std()
    return signal * (rms / spread) if spread > 0 else signal


def _chirp(rng: np.random.Generator, n: int, f0: float, f1: float, amplitude: float) -> np.ndarray:
    t = np.arange(n) / RATE_HZ
    duration = max(t[-1], 1.0 / RATE_HZ)
    rate = np.log(f1 / f0) / duration
    phase = 2 * np.pi * f0 * (np.exp(rate * t) - 1.0) / rate
    return amplitude * np.sin(phase + rng.uniform(0, 2 * np.pi))


def _first_order(signal: np.ndarray, tau_s: float) -> np.ndarray:
    alpha = (1.0 / RATE_HZ) / tau_s
    out = np.empty(len(signal))
    state = 0.0
    for i, value in enumerate(signal.tolist()):
        out[i] = state
        state += alpha * (value - state)
    return out


def _steps(rng: np.random.Generator, n: int, level: float) -> np.ndarray:
    held = np.empty(n)
    k = 0
    while k < n:
        hold = int(rng.uniform(0.3, 1.5) * RATE_HZ)
        held[k : k + hold] = rng.uniform(-level, level)
        k += hold
    return _first_order(held, 0.050)


def synthetic_setpoints(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """[n, 3] rate setpoints in deg/s (see the module docstring)."""
    if kind not in KINDS:
        raise ValueError(f"unknown synthetic kind {kind!r}; choose one of {KINDS}")
    axes = []
    for k in range(3):
        scale = LIMITS_DPS[k] / 60.0
        noise = _band_limited_noise(rng, n, 0.1, 4.0, 20.0)
        chirp = _chirp(rng, n, 0.2, 8.0, 30.0)
        steps = _steps(rng, n, 45.0)
        signal = {"noise": noise, "chirp": chirp, "steps": steps}.get(kind)
        if signal is None:
            signal = 0.6 * noise + 0.4 * chirp + 0.5 * steps
        axes.append(np.clip(signal * scale, -LIMITS_DPS[k], LIMITS_DPS[k]))
    return np.stack(axes, axis=1)


def synthetic_gyro(rng: np.random.Generator, setpoint: np.ndarray, airborne: np.ndarray) -> np.ndarray:
    """[n, 3] measured rates (deg/s, sensor frame: y is negated, the PID measures -gyro.y)."""
    n = len(setpoint)
    t = np.arange(n) / RATE_HZ
    gyro = np.empty((n, 3))
    for k in range(3):
        tau = rng.uniform(0.030, 0.060)
        walk = np.cumsum(rng.standard_normal(n)) * 0.2
        walk -= np.convolve(walk, np.ones(500) / 500, mode="same")  # keep the disturbance zero-mean
        disturbance = walk * (4.0 / max(walk.std(), 1e-9))
        y = _first_order((setpoint[:, k] + disturbance) * airborne, tau)
        vibration = np.zeros(n)
        for _ in range(3):
            vibration += rng.uniform(0.1, 0.4) * np.sin(
                2 * np.pi * rng.uniform(60, 200) * t + rng.uniform(0, 6.3)
            )
        noise = rng.normal(0.0, rng.uniform(0.1, 0.3), n)
        gyro[:, k] = y + vibration * airborne + noise
    gyro[:, 1] = -gyro[:, 1]
    return gyro


def synthetic_columns(
    seed: int | Sequence[int], duration_s: float, kind: str = "mixed", ground_s: float = GROUND_S
):
    """The logged columns (firmware names, float32; ``timestamp_us`` int64 at exactly 2 ms)."""
    duration_s = check_duration(duration_s, ground_s)
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * RATE_HZ))
    n_ground = int(round(ground_s * RATE_HZ))
    airborne = np.zeros(n)
    airborne[n_ground:] = 1.0
    setpoint = synthetic_setpoints(rng, n, kind) * airborne[:, None]
    setpoint = setpoint.astype(np.float32)
    gyro = synthetic_gyro(rng, setpoint.astype(np.float64), airborne).astype(np.float32)
    thrust_off = airborne == 0
    terms = rate_pid_terms(setpoint, gyro, reset_mask=thrust_off)
    columns = {"timestamp_us": np.arange(n, dtype=np.int64) * 2000}
    for k in range(3):
        columns[SETPOINT_CHANNELS[k]] = setpoint[:, k]
        columns[GYRO_CHANNELS[k]] = gyro[:, k]
    for term in ("P", "I", "D"):
        for k, name in enumerate(pid_channels(term)):
            columns[name] = terms[term.lower()][:, k]
    return columns


def _fields(name: str, columns: dict, notes: str) -> dict:
    channels = [{"name": "timestamp_us", "dtype": "int64", "unit": "us"}]
    for key in columns:
        if key != "timestamp_us":
            unit = "cmd" if key.startswith("pid_rate.") else "deg/s"
            channels.append({"name": key, "dtype": "float32", "unit": unit})
    return {
        "name": name,
        "source_kind": "synthetic",
        "channels": channels,
        "rate_hz": RATE_HZ,
        "synchronous": True,
        "notes": notes,
    }


def _describe(seed, duration_s: float, kind: str) -> tuple[str, str]:
    seed_text = "-".join(str(s) for s in np.atleast_1d(seed))
    name = f"synthetic-{kind}-seed{seed_text}"
    notes = (
        f"training.data.synthetic kind={kind} seed={seed_text} duration_s={duration_s} ground_s={GROUND_S}"
    )
    return name, notes


def synthetic_flight(seed: int | Sequence[int], duration_s: float = 20.0, kind: str = "mixed") -> Flight:
    columns = synthetic_columns(seed, duration_s, kind)
    name, notes = _describe(seed, duration_s, kind)
    return flight_from_dataset(dataset_in_memory(_fields(name, columns, notes), columns, name))


def write_synthetic_dataset(
    out_dir: str | Path, seed: int, n_flights: int, duration_s: float = 20.0, kind: str = "mixed"
) -> list[Path]:
    """``n_flights`` datasets ``out_dir/flight_000`` ... (flight i uses the seed sequence [seed, i]). Each
    appears complete or not at all; if one cannot be written (a full disk), the error names the flights
    already written, which stay."""
    out_dir = Path(out_dir)
    duration_s = check_duration(duration_s)
    if isinstance(n_flights, bool) or not isinstance(n_flights, int) or not 1 <= n_flights <= MAX_FLIGHTS:
        raise UserFacingError(f"synthetic flights: {n_flights!r}; between 1 and {MAX_FLIGHTS}")
    paths = []
    for i in range(n_flights):
        columns = synthetic_columns([seed, i], duration_s, kind)
        name, notes = _describe([seed, i], duration_s, kind)
        path = out_dir / f"flight_{i:03d}"
        try:
            write_dataset(path, _fields(name, columns, notes), columns)
        except UserFacingError as exc:
            done = f"{len(paths)} complete flights are in {out_dir} ({paths[0].name}..{paths[-1].name})"
            raise UserFacingError(f"{exc}; {done if paths else 'no flight was written'}") from None
        paths.append(path)
    return paths
