"""The fast paths are the slow ones, bit for bit: training.pid's rate PID (pid_step, pid_step_axes) against
the numpy form it had, and the patch's hook arithmetic and frames against the protocol modules."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from crazyflie_sim.firmware.patch import (
    ReplyParser,
    encode_request,
    f32,
    hook_inputs,
    rate_to_wire,
    wire_rates,
)
from neurocf_common.protocols import appstream
from neurocf_common.protocols import uart as wire
from training.pid import DEFAULT_RATE_GAINS, DT, PidGains, PidState, pid_step, pid_step_axes

F32 = np.float32


def _nf(x: float) -> float:
    """The rounding pid_step had: numpy's float32 cast."""
    with np.errstate(over="ignore", invalid="ignore"):
        return float(F32(x))


def _lpf_coefficients(sample_hz: float, cutoff_hz: float) -> tuple[float, ...]:
    fr = F32(sample_hz) / F32(cutoff_hz)
    ohm = F32(np.tan(F32(math.pi) / fr))
    cos45 = F32(np.cos(F32(math.pi) / F32(4.0)))
    c = F32(1.0) + F32(2.0) * cos45 * ohm + ohm * ohm
    b0 = ohm * ohm / c
    a1 = F32(2.0) * (ohm * ohm - F32(1.0)) / c
    a2 = (F32(1.0) - F32(2.0) * cos45 * ohm + ohm * ohm) / c
    return float(b0), float(F32(2.0) * b0), float(b0), float(a1), float(a2)


def reference_pid_step(gains: PidGains, state: PidState, desired: float, measured: float, dt: float = DT):
    """pid_step as it was before the speed-up (numpy roundings throughout), kept here as the pin."""
    kp, ki, kd, kff = _nf(gains.kp), _nf(gains.ki), _nf(gains.kd), _nf(gains.kff)
    dt = _nf(dt)
    error = _nf(_nf(desired) - _nf(measured))
    p = _nf(kp * error)
    deriv = _nf(_nf(error - state.prev_error) / dt)
    d1, d2 = state.lpf_d1, state.lpf_d2
    if gains.d_lpf_cutoff_hz is not None:
        b0, b1, b2, a1, a2 = _lpf_coefficients(1.0 / dt, gains.d_lpf_cutoff_hz)
        d0 = _nf(_nf(deriv - _nf(d1 * a1)) - _nf(d2 * a2))
        if not math.isfinite(d0):
            d0 = deriv
        deriv, d1, d2 = _nf(_nf(_nf(d0 * b0) + _nf(d1 * b1)) + _nf(d2 * b2)), d0, d1
    if math.isnan(deriv):
        deriv = 0.0
    d = _nf(kd * deriv)
    integ = _nf(state.integ + error * dt)
    limit = _nf(gains.i_limit)
    if limit != 0.0:
        integ = min(max(integ, -limit), limit)
    i = _nf(ki * integ)
    output = _nf(_nf(_nf(p + d) + i) + _nf(kff * _nf(desired)))
    if gains.output_limit != 0.0:
        out_limit = _nf(gains.output_limit)
        output = min(max(output, -out_limit), out_limit)
    return (p, i, d, output), (integ, error, d1, d2)


def bits(values) -> bytes:
    return struct.pack(f"<{len(values)}d", *values)


SPECIAL = [0.0, -0.0, 1e-45, -1e-45, 1e-40, 3.4028234e38, -3.4028234e38, 3.5e38, -1e39, math.inf, -math.inf,
           math.nan, 0.1, 1 / 3, 16777217.0, 2.5, -2.5, 1e6, -1e6]  # fmt: skip


def _inputs(rng: np.random.Generator, n: int) -> list[float]:
    scale = rng.choice([1e-3, 1.0, 100.0, 3000.0, 1e7], size=n)
    values = (rng.standard_normal(n) * scale).tolist()
    picks = rng.integers(0, len(SPECIAL), size=n)
    special = rng.random(n) < 0.08
    return [SPECIAL[picks[k]] if special[k] else values[k] for k in range(n)]


GAIN_SETS = [
    DEFAULT_RATE_GAINS["roll"],
    DEFAULT_RATE_GAINS["yaw"],
    PidGains(kp=0.1, ki=-0.0, kd=1e-3, i_limit=0.0, output_limit=500.3, kff=0.7),
    PidGains(kp=250.0, ki=500.0, kd=2.5, i_limit=33.3, d_lpf_cutoff_hz=30.0),
    PidGains(kp=1e30, ki=1e30, kd=1e30, i_limit=1e39, output_limit=1e-50, kff=1e30),
]


@pytest.mark.parametrize("gains", GAIN_SETS, ids=lambda g: f"kp{g.kp}-lpf{g.d_lpf_cutoff_hz}")
def test_pid_step_is_the_numpy_form_bit_for_bit(gains):
    rng = np.random.default_rng(7)
    n = 3000
    desired, measured = _inputs(rng, n), _inputs(rng, n)
    state, ref_state = PidState(), (0.0, 0.0, 0.0, 0.0)
    for k in range(n):
        if k % 97 == 0:
            state, ref_state = state.reset(), (0.0, 0.0, ref_state[2], ref_state[3])
        terms, state = pid_step(gains, state, desired[k], measured[k])
        ref_terms, ref_state = reference_pid_step(gains, PidState(*ref_state), desired[k], measured[k])
        got = bits((terms.p, terms.i, terms.d, terms.output, state.integ, state.prev_error, state.lpf_d1,
                    state.lpf_d2))  # fmt: skip
        assert got == bits((*ref_terms, *ref_state)), f"step {k}: {desired[k]!r}, {measured[k]!r}"


def test_three_axes_at_once_are_three_single_steps():
    rng = np.random.default_rng(11)
    for gains in (GAIN_SETS[:3], [GAIN_SETS[0], GAIN_SETS[3], GAIN_SETS[1]], [GAIN_SETS[4]] * 3):
        states = [PidState()] * 3
        singles = [PidState()] * 3
        for k in range(1500):
            desired, measured = _inputs(rng, 3), _inputs(rng, 3)
            terms, states = pid_step_axes(gains, states, desired, measured)
            for a in range(3):
                t, singles[a] = pid_step(gains[a], singles[a], desired[a], measured[a])
                assert bits((terms[a].p, terms[a].i, terms[a].d, terms[a].output)) == bits(
                    (t.p, t.i, t.d, t.output)
                ), f"step {k} axis {a}"
                assert bits(tuple(vars(states[a]).values())) == bits(tuple(vars(singles[a]).values()))


def test_the_hook_rounds_and_quantises_like_the_protocol_modules():
    rng = np.random.default_rng(3)
    for _ in range(4000):
        sp, meas = _inputs(rng, 3), _inputs(rng, 3)
        sp32, meas32, error = hook_inputs(sp, meas)
        assert bits(sp32 + meas32) == bits(tuple(_nf(v) for v in sp + meas))
        assert bits(error) == bits(tuple(_nf(_nf(a) - _nf(b)) for a, b in zip(sp, meas, strict=True)))
        setpoint_w, measured_w = wire_rates(sp32, meas32)
        with np.errstate(over="ignore", invalid="ignore"):  # the references warn on overflowing casts
            assert list(setpoint_w + measured_w) == wire.rate_to_wire(sp + meas).tolist()
            assert [rate_to_wire(v) for v in sp] == [appstream.rate_to_wire(v) for v in sp]
    assert f32(1e39) == math.inf and f32(-1e39) == -math.inf and math.isnan(f32(math.nan))


def test_request_frames_and_reply_parsing_match_the_protocol_module():
    rng = np.random.default_rng(5)
    for seq in range(300):
        setpoint = tuple(int(v) for v in rng.integers(-32768, 32768, 3))
        measured = tuple(int(v) for v in rng.integers(-32768, 32768, 3))
        armed = bool(seq % 3)
        expected = wire.encode_request(wire.Request(seq & 0xFF, int(armed), setpoint, measured))
        assert encode_request(seq, armed, setpoint, measured) == expected
    # a stream of replies, garbage, truncated and corrupted frames: the same frames and error counts
    stream = bytearray()
    for k in range(400):
        reply = wire.encode_reply(
            wire.Reply(k & 0xFF, 0x05, tuple(int(v) for v in rng.integers(-999, 999, 9)))
        )
        kind = k % 5
        if kind == 1:
            stream += bytes(rng.integers(0, 256, int(rng.integers(1, 30)), dtype=np.uint8))
        elif kind == 2:
            reply = reply[:10]
        elif kind == 3:
            reply = reply[:7] + bytes([reply[7] ^ 0x40]) + reply[8:]
        stream += reply
    fast, slow = ReplyParser(), wire.FrameParser(wire.TYPE_REPLY)
    chunks = np.split(
        np.frombuffer(bytes(stream), dtype=np.uint8), np.sort(rng.integers(0, len(stream), 200))
    )
    got = [f for c in chunks for f in fast.feed(c.tobytes())]
    assert got == slow.feed(bytes(stream))
    assert fast.bad_frames == slow.crc_errors + slow.header_errors > 0
    assert fast.frames_ok == slow.frames_ok > 200


def test_the_simulators_three_axis_step_replays_a_real_flight_like_the_pinned_replay(shared_data):
    """rate_pid_terms reproduces the logged terms of the authors' flights exactly (pid-check); the
    simulator's pid_step_axes gives the same bits over a real log's setpoints and gyro."""
    from training.data.flight import load_flight
    from training.pid import measured_rates, rate_pid_terms

    flight = load_flight(shared_data / "crazyflie-suite" / "pid_flown" / "log00")
    setpoint, gyro = np.asarray(flight.setpoint[:3000]), np.asarray(flight.gyro[:3000])
    replay = rate_pid_terms(setpoint, gyro)
    measured = measured_rates(gyro).tolist()
    gains = [DEFAULT_RATE_GAINS[a] for a in ("roll", "pitch", "yaw")]
    states = [PidState()] * 3
    for k in range(len(setpoint)):
        terms, states = pid_step_axes(gains, states, setpoint[k].tolist(), measured[k])
        for a in range(3):
            assert (terms[a].p, terms[a].i, terms[a].d) == (
                replay["p"][k, a],
                replay["i"][k, a],
                replay["d"][k, a],
            ), f"tick {k} axis {a}"
            assert terms[a].output == replay["raw_output"][k, a]
