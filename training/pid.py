"""The Crazyflie's innermost rate PID, re-implemented the way firmware 2023.02 runs it, in float32.

Per axis and per 2 ms tick (``pid.c: pidUpdate``, every operation rounded to float32)::

    e      = desired - measured                    measured: gyro.x, -gyro.y (pitch), gyro.z
    P      = kp * e
    deriv  = (e - e_prev) / dt                     D on the error, not on the measurement
    deriv  = lpf2p(deriv)                          only if the D filter is enabled (off in 2023.02)
    D      = kd * deriv                            (NaN deriv -> 0)
    integ  = clamp(integ + e * dt, -iLimit, iLimit)   the clamp is on the integrated error
    I      = ki * integ
    out    = ((P + D) + I) + kff * desired         clamped to +-outputLimit when that is non-zero
    cmd    = saturateSignedInt16(out)              clamp to +-32767, then truncate toward zero

``controller_pid.c`` runs this after the attitude loop and, when the commanded thrust is 0, calls
``pidReset`` *after* the update: ``integ = 0`` and ``e_prev = 0`` (the D filter keeps its state). So a
tick on the ground still shows P = kp*e, I = ki*(e*dt) and D = kd*e/dt: one step from a zero state.

Gains are the firmware's float constants: dt = 1.0f/500, iLimit = 33.3f (roll, pitch), 166.7f (yaw).
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

F32 = np.float32
INT16_LIMIT = 32767  # saturateSignedInt16 uses +-INT16_MAX so the value can be negated safely
AXES = ("roll", "pitch", "yaw")
RATE_HZ = 500.0
DT = float(F32(1.0) / F32(500.0))


_F32_STRUCT = struct.Struct("f")
_pack_f32 = _F32_STRUCT.pack
_unpack_f32 = _F32_STRUCT.unpack


def _f(x: float) -> float:
    """Round a Python float to the nearest float32 (exact for one +, -, * or / of two float32 values).

    ``struct``'s ``(float)x`` cast is numpy's float32 cast, bit for bit, and three times cheaper; it
    refuses values beyond float32's range, where numpy's cast gives +-inf, so those take numpy's path."""
    try:
        return _unpack_f32(_pack_f32(x))[0]
    except OverflowError:
        return float(F32(x))


@dataclass(frozen=True)
class PidGains:
    kp: float
    ki: float
    kd: float
    i_limit: float
    output_limit: float = 0.0  # 0: no limit (DEFAULT_PID_OUTPUT_LIMIT)
    kff: float = 0.0
    d_lpf_cutoff_hz: float | None = None  # None: D unfiltered (ATTITUDE_RATE_LPF_ENABLE false)


DEFAULT_RATE_GAINS: dict[str, PidGains] = {
    "roll": PidGains(kp=250.0, ki=500.0, kd=2.5, i_limit=33.3),
    "pitch": PidGains(kp=250.0, ki=500.0, kd=2.5, i_limit=33.3),
    "yaw": PidGains(kp=120.0, ki=16.7, kd=0.0, i_limit=166.7),
}


@dataclass(frozen=True)
class Lpf2pCoefficients:
    """Second-order Butterworth low-pass as ``filter.c: lpf2pSetCutoffFreq`` computes it (float32), the one
    design of it in the project (the simulator's sensor filters take these coefficients too)::

        ohm = tan(pi fc / fs),  c = 1 + 2 cos(pi/4) ohm + ohm^2
        b0 = ohm^2 / c,  b1 = 2 b0,  b2 = b0
        a1 = 2 (ohm^2 - 1) / c,  a2 = (1 - 2 cos(pi/4) ohm + ohm^2) / c
    """

    b0: float
    b1: float
    b2: float
    a1: float
    a2: float

    @staticmethod
    def design(sample_hz: float, cutoff_hz: float) -> Lpf2pCoefficients:
        fr = F32(sample_hz) / F32(cutoff_hz)
        ohm = F32(np.tan(F32(math.pi) / fr))
        cos45 = F32(np.cos(F32(math.pi) / F32(4.0)))
        c = F32(1.0) + F32(2.0) * cos45 * ohm + ohm * ohm
        b0 = ohm * ohm / c
        a1 = F32(2.0) * (ohm * ohm - F32(1.0)) / c
        a2 = (F32(1.0) - F32(2.0) * cos45 * ohm + ohm * ohm) / c
        return Lpf2pCoefficients(float(b0), float(F32(2.0) * b0), float(b0), float(a1), float(a2))

    def apply(self, d1: float, d2: float, sample: float) -> tuple[float, float, float]:
        """One step: (delay1, delay2, x) -> (y, new delay1, new delay2); non-finite state restarts at x."""
        d0 = _f(_f(sample - _f(d1 * self.a1)) - _f(d2 * self.a2))
        if not math.isfinite(d0):
            d0 = sample
        y = _f(_f(_f(d0 * self.b0) + _f(d1 * self.b1)) + _f(d2 * self.b2))
        return y, d0, d1


@functools.lru_cache(maxsize=16)
def _lpf(sample_hz: float, cutoff_hz: float) -> Lpf2pCoefficients:
    return Lpf2pCoefficients.design(sample_hz, cutoff_hz)


@dataclass(frozen=True)
class PidState:
    integ: float = 0.0
    prev_error: float = 0.0
    lpf_d1: float = 0.0
    lpf_d2: float = 0.0

    @staticmethod
    def zero() -> PidState:
        return PidState()

    def reset(self) -> PidState:
        """``pidReset``: integral and previous error to 0; the D filter's delay line is left alone."""
        return PidState(0.0, 0.0, self.lpf_d1, self.lpf_d2)


@dataclass(frozen=True)
class PidTerms:
    p: float
    i: float
    d: float
    output: float  # before the int16 saturation


def saturate_int16(value: float) -> int:
    """``saturateSignedInt16``: clamp to +-32767, then the C cast truncates toward zero (NaN -> 0)."""
    if math.isnan(value):
        return 0
    if value > INT16_LIMIT:
        return INT16_LIMIT
    if value < -INT16_LIMIT:
        return -INT16_LIMIT
    return int(value)


def pid_step(
    gains: PidGains, state: PidState, desired: float, measured: float, dt: float = DT
) -> tuple[PidTerms, PidState]:
    """One ``pidUpdate`` (equations in the module docstring). Pure: returns the terms and the new state.

    Every operation is rounded to float32 by ``_f``; the body is written out with the roundings inlined
    (``u(k(x))[0]`` is ``_f(x)``) because the simulator calls it three times per 2 ms tick. A value beyond
    float32's range makes ``struct`` raise; then the step is recomputed with ``_f``'s numpy fallback."""
    try:
        return _pid_step_inline(gains, state, desired, measured, dt)
    except OverflowError:
        return _pid_step_plain(gains, state, desired, measured, dt)


def _pid_step_inline(
    gains: PidGains, state: PidState, desired: float, measured: float, dt: float
) -> tuple[PidTerms, PidState]:
    k, u = _pack_f32, _unpack_f32
    kp, ki, kd, kff = u(k(gains.kp))[0], u(k(gains.ki))[0], u(k(gains.kd))[0], u(k(gains.kff))[0]
    dt = u(k(dt))[0]
    desired = u(k(desired))[0]
    error = u(k(desired - u(k(measured))[0]))[0]
    p = u(k(kp * error))[0]
    deriv = u(k(u(k(error - state.prev_error))[0] / dt))[0]
    d1, d2 = state.lpf_d1, state.lpf_d2
    if gains.d_lpf_cutoff_hz is not None:
        deriv, d1, d2 = _lpf(1.0 / dt, gains.d_lpf_cutoff_hz).apply(d1, d2, deriv)
    if deriv != deriv:
        deriv = 0.0
    d = u(k(kd * deriv))[0]
    integ = u(k(state.integ + error * dt))[0]  # fused multiply-add, as the firmware's compiler emits
    limit = u(k(gains.i_limit))[0]
    if limit != 0.0:
        integ = min(max(integ, -limit), limit)
    i = u(k(ki * integ))[0]
    output = u(k(u(k(u(k(p + d))[0] + i))[0] + u(k(kff * desired))[0]))[0]
    if gains.output_limit != 0.0:
        out_limit = u(k(gains.output_limit))[0]
        output = min(max(output, -out_limit), out_limit)
    return PidTerms(p, i, d, output), PidState(integ, error, d1, d2)


def _pid_step_plain(
    gains: PidGains, state: PidState, desired: float, measured: float, dt: float
) -> tuple[PidTerms, PidState]:
    """``pid_step`` one rounding per ``_f`` call: the readable form, and the path for overflowing values."""
    kp, ki, kd, kff = _f(gains.kp), _f(gains.ki), _f(gains.kd), _f(gains.kff)
    dt = _f(dt)
    error = _f(_f(desired) - _f(measured))
    p = _f(kp * error)
    deriv = _f(_f(error - state.prev_error) / dt)
    d1, d2 = state.lpf_d1, state.lpf_d2
    if gains.d_lpf_cutoff_hz is not None:
        deriv, d1, d2 = _lpf(1.0 / dt, gains.d_lpf_cutoff_hz).apply(d1, d2, deriv)
    if math.isnan(deriv):
        deriv = 0.0
    d = _f(kd * deriv)
    integ = _f(state.integ + error * dt)  # fused multiply-add, as the firmware's compiler emits
    limit = _f(gains.i_limit)
    if limit != 0.0:
        integ = min(max(integ, -limit), limit)
    i = _f(ki * integ)
    output = _f(_f(_f(p + d) + i) + _f(kff * _f(desired)))
    if gains.output_limit != 0.0:
        out_limit = _f(gains.output_limit)
        output = min(max(output, -out_limit), out_limit)
    return PidTerms(p, i, d, output), PidState(integ, error, d1, d2)


_F32X3 = struct.Struct("3f")


def pid_step_axes(
    gains: Sequence[PidGains],
    states: Sequence[PidState],
    desired: Sequence[float],
    measured: Sequence[float],
    dt: float = DT,
) -> tuple[list[PidTerms], list[PidState]]:
    """``pid_step`` on three axes at once, the same bits: every rounding is one ``struct`` call for the
    three axes (the simulator's rate stage calls this every 2 ms). Axes with the D filter on, or values
    beyond float32's range, go through ``pid_step`` one axis at a time."""
    if len(gains) != 3 or len(states) != 3 or len(desired) != 3 or len(measured) != 3:
        raise ValueError("pid_step_axes takes three gains, states, setpoints and measurements")
    g0, g1, g2 = gains
    if g0.d_lpf_cutoff_hz is None and g1.d_lpf_cutoff_hz is None and g2.d_lpf_cutoff_hz is None:
        try:
            return _pid_step_axes_inline(gains, states, desired, measured, dt)
        except OverflowError:
            pass
    pairs = [pid_step(g, s, d, m, dt) for g, s, d, m in zip(gains, states, desired, measured, strict=True)]
    return [t for t, _ in pairs], [s for _, s in pairs]


def _pid_step_axes_inline(gains, states, desired, measured, dt):
    k, u = _F32X3.pack, _F32X3.unpack
    g0, g1, g2 = gains
    s0, s1, s2 = states
    kp0, kp1, kp2 = u(k(g0.kp, g1.kp, g2.kp))
    ki0, ki1, ki2 = u(k(g0.ki, g1.ki, g2.ki))
    kd0, kd1, kd2 = u(k(g0.kd, g1.kd, g2.kd))
    kf0, kf1, kf2 = u(k(g0.kff, g1.kff, g2.kff))
    lim0, lim1, lim2 = u(k(g0.i_limit, g1.i_limit, g2.i_limit))
    dt = _unpack_f32(_pack_f32(dt))[0]
    d0, d1, d2 = u(k(*desired))
    m0, m1, m2 = u(k(*measured))
    e0, e1, e2 = u(k(d0 - m0, d1 - m1, d2 - m2))
    p0, p1, p2 = u(k(kp0 * e0, kp1 * e1, kp2 * e2))
    r0, r1, r2 = u(k(e0 - s0.prev_error, e1 - s1.prev_error, e2 - s2.prev_error))
    v0, v1, v2 = u(k(r0 / dt, r1 / dt, r2 / dt))
    if v0 != v0:
        v0 = 0.0
    if v1 != v1:
        v1 = 0.0
    if v2 != v2:
        v2 = 0.0
    dd0, dd1, dd2 = u(k(kd0 * v0, kd1 * v1, kd2 * v2))
    # fused multiply-add, as the firmware's compiler emits
    n0, n1, n2 = u(k(s0.integ + e0 * dt, s1.integ + e1 * dt, s2.integ + e2 * dt))
    if lim0 != 0.0:
        n0 = min(max(n0, -lim0), lim0)
    if lim1 != 0.0:
        n1 = min(max(n1, -lim1), lim1)
    if lim2 != 0.0:
        n2 = min(max(n2, -lim2), lim2)
    i0, i1, i2 = u(k(ki0 * n0, ki1 * n1, ki2 * n2))
    f0, f1, f2 = u(k(kf0 * d0, kf1 * d1, kf2 * d2))
    a0, a1, a2 = u(k(p0 + dd0, p1 + dd1, p2 + dd2))
    a0, a1, a2 = u(k(a0 + i0, a1 + i1, a2 + i2))
    o = list(u(k(a0 + f0, a1 + f1, a2 + f2)))
    for axis, g in enumerate(gains):
        if g.output_limit != 0.0:
            out_limit = _unpack_f32(_pack_f32(g.output_limit))[0]
            o[axis] = min(max(o[axis], -out_limit), out_limit)
    terms = [PidTerms(p0, i0, dd0, o[0]), PidTerms(p1, i1, dd1, o[1]), PidTerms(p2, i2, dd2, o[2])]
    new_states = [
        PidState(n0, e0, s0.lpf_d1, s0.lpf_d2),
        PidState(n1, e1, s1.lpf_d1, s1.lpf_d2),
        PidState(n2, e2, s2.lpf_d1, s2.lpf_d2),
    ]
    return terms, new_states


@dataclass(frozen=True)
class RateTerms:
    p: tuple[float, float, float]
    i: tuple[float, float, float]
    d: tuple[float, float, float]
    output: tuple[int, int, int]  # int16-saturated commands, as the power distribution receives them


def measured_rates(gyro_dps):
    """The rate loop's measurement from the sensor-frame gyro: (gyro.x, -gyro.y, gyro.z)."""
    g = np.asarray(gyro_dps, dtype=np.float32)
    return np.stack([g[..., 0], -g[..., 1], g[..., 2]], axis=-1)


@dataclass
class RatePid:
    """Three axes of the rate PID with their state (a thin holder around ``pid_step``)."""

    gains: Mapping[str, PidGains] = field(default_factory=lambda: dict(DEFAULT_RATE_GAINS))
    dt: float = DT
    states: dict[str, PidState] = field(default_factory=lambda: {a: PidState.zero() for a in AXES})

    def step(self, setpoint_dps, gyro_dps, thrust: float | None = None) -> RateTerms:
        """One tick. ``thrust == 0`` resets the state after the update, as ``controller_pid.c`` does."""
        measured = measured_rates(gyro_dps).tolist()
        terms = []
        for axis, desired, meas in zip(AXES, list(setpoint_dps), measured, strict=True):
            t, self.states[axis] = pid_step(
                self.gains[axis], self.states[axis], float(desired), meas, self.dt
            )
            terms.append(t)
        if thrust is not None and thrust == 0:
            self.reset()
        return RateTerms(
            tuple(t.p for t in terms),
            tuple(t.i for t in terms),
            tuple(t.d for t in terms),
            tuple(saturate_int16(t.output) for t in terms),
        )

    def reset(self) -> None:
        self.states = {a: s.reset() for a, s in self.states.items()}


def _axis_terms(
    gains: PidGains,
    desired: np.ndarray,
    measured: np.ndarray,
    dt: float,
    reset_after: np.ndarray,
    resync: Mapping[int, PidState],
) -> dict[str, np.ndarray]:
    """One axis over T ticks. Everything without state is vectorised; the integral clamp and the D filter
    are the only recurrences and run as a scalar loop."""
    n = len(desired)
    dt32 = F32(dt)
    error = (desired - measured).astype(np.float32)
    # The state entering each tick: zero at the start and after a reset tick, loaded where resynced.
    zero_before = np.zeros(n, dtype=bool)
    zero_before[0] = True
    zero_before[1:] = reset_after[:-1]
    prev_error = np.empty(n, dtype=np.float32)
    prev_error[0] = 0.0
    prev_error[1:] = error[:-1]
    prev_error[zero_before] = 0.0
    for index, state in resync.items():
        prev_error[index] = state.prev_error
    deriv = ((error - prev_error) / dt32).astype(np.float32)
    if gains.d_lpf_cutoff_hz is not None:
        lpf = _lpf(1.0 / dt, gains.d_lpf_cutoff_hz)
        d1 = d2 = 0.0
        values = deriv.tolist()
        for t in range(n):
            if t in resync:
                d1, d2 = resync[t].lpf_d1, resync[t].lpf_d2
            values[t], d1, d2 = lpf.apply(d1, d2, values[t])
        deriv = np.asarray(values, dtype=np.float32)
    deriv[np.isnan(deriv)] = 0.0
    p = (F32(gains.kp) * error).astype(np.float32)
    d = (F32(gains.kd) * deriv).astype(np.float32)

    # GCC contracts ``integ += error * dt`` into one fused multiply-add on the Cortex-M4F (-ffp-contract=fast
    # is its default): the product is exact (24 + 24 bits fit in a double) and is rounded once, with the sum.
    increment = (error.astype(np.float64) * float(dt32)).tolist()
    limit = _f(gains.i_limit)
    zero_list = zero_before.tolist()
    integ = np.empty(n, dtype=np.float32)
    acc = 0.0
    for t in range(n):
        if t in resync:
            acc = resync[t].integ
        elif zero_list[t]:
            acc = 0.0
        acc = float(F32(acc + increment[t]))
        if limit != 0.0:
            acc = min(max(acc, -limit), limit)
        integ[t] = acc
    i = (F32(gains.ki) * integ).astype(np.float32)
    ff = (F32(gains.kff) * desired).astype(np.float32)
    output = (((p + d).astype(np.float32) + i).astype(np.float32) + ff).astype(np.float32)
    if gains.output_limit != 0.0:
        output = np.clip(output, -F32(gains.output_limit), F32(gains.output_limit))
    saturated = np.trunc(np.clip(np.nan_to_num(output, nan=0.0), -INT16_LIMIT, INT16_LIMIT)).astype(np.int16)
    return {"p": p, "i": i, "d": d, "output": saturated, "raw_output": output, "integ": integ}


def rate_pid_terms(
    setpoint,
    gyro,
    gains: Mapping[str, PidGains] = DEFAULT_RATE_GAINS,
    dt: float = DT,
    reset_mask=None,
    resync: Mapping[int, Mapping[str, PidState]] | None = None,
) -> dict[str, np.ndarray]:
    """The rate PID over a whole log: setpoint and gyro [T, 3] (deg/s, gyro in the sensor frame).

    ``reset_mask[t]`` true: thrust was 0 at tick t, so the state is reset after it. ``resync`` maps a
    tick index to per-axis states loaded before that tick (to restart after dropped samples).
    Returns [T, 3] arrays: float32 ``p, i, d``; ``output`` int16, the saturated command the power
    distribution receives (as ``RateTerms.output``); ``raw_output`` float32, the sum before saturation
    (``PidTerms.output``); ``integ`` float32, the integrated error after each tick."""
    setpoint = np.asarray(setpoint, dtype=np.float32)
    gyro = np.asarray(gyro, dtype=np.float32)
    if setpoint.shape != gyro.shape or setpoint.ndim != 2 or setpoint.shape[1] != 3:
        raise ValueError(f"setpoint and gyro must both be [T, 3]; got {setpoint.shape} and {gyro.shape}")
    measured = measured_rates(gyro)
    n = len(setpoint)
    reset_after = np.zeros(n, dtype=bool) if reset_mask is None else np.asarray(reset_mask, dtype=bool)
    if reset_after.shape != (n,):
        raise ValueError(f"reset_mask must have shape ({n},), got {reset_after.shape}")
    resync = resync or {}
    per_axis = [
        _axis_terms(
            gains[axis],
            setpoint[:, k],
            measured[:, k],
            dt,
            reset_after,
            {t: states[axis] for t, states in resync.items()},
        )
        for k, axis in enumerate(AXES)
    ]
    return {key: np.stack([a[key] for a in per_axis], axis=1) for key in per_axis[0]}
