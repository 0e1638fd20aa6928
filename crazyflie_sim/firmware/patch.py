"""The firmware patch inside the simulated Crazyflie: the ``bcTeensy`` deck driver and its rate-loop hook.

This is ``cf_firmware_patch/src/snn_teensy_deck.c`` as the simulator runs it. Per 500 Hz attitude period
(``SnnPatch.step``, called by the controller where ``snnRateHookApply`` sits in ``controller_pid.c``)::

    1. RX: every reply chunk the deck's UART delivered by now is parsed (the protocol's parser); each
       complete frame goes to snn_link.on_reply(reply, t_rx) with the arrival time of its last byte,
       parser errors to snn_link.on_bad_frames                   (the firmware's RX task)
    2. request n = (++seq, armed = thrust > 0, rate setpoints and measured rates in 0.1 deg/s) is sent
       to the deck port; snn_link.on_request_sent(seq, t)
    3. the stock rate PID runs (training.pid via StockPidRateStage), saturated to int16 (the firmware
       runs it before the hook; it shares no state with the link, so the order changes no bit)
    4. applied = snn_link.select(pid, setpoint - measured, armed, t); torque = (int16) applied,
       truncated and saturated to +-32767 as snnSaturate does
    5. when snn_ctl.stream = 1, the period's sample joins the app-channel stream (2 per packet)

The decision rules are the C library's (``crazyflie_sim/patch_c/link_state.py`` loads the exact
``snn_link.c``). Without a deck port the requests go nowhere and the link stays "no deck": the stock PID
flies, bit for bit as without the patch. A port (``crazyflie_sim/deck/bridge.py``) is the UART to a
simulated deck: ``send(frame, now_us)`` and ``receive(now_us) -> [(t_rx_us, bytes), ...]``, the chunks
whose last byte has arrived by ``now_us``. Parameters (``snn_ctl.*``) take effect at the next period, as
the firmware rereads them every period. Variables: ``register_variables`` (docs/cf-patch-variables.md).

The driver's link-loss failsafe task (``snn_failsafe.c``, ``crazyflie_sim/patch_c/failsafe.py``) keeps
its state here (``safe``, the ``snn_safe.landMs`` parameter in ``params.land_ms``); the simulated
Crazyflie ticks it and carries out its landing (``SimCrazyflie._failsafe_tick``).
"""

from __future__ import annotations

import binascii
import ctypes
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from crazyflie_sim.firmware.rate_stage import (
    SOURCE_PID,
    SOURCE_SNN,
    RateInput,
    RateOutput,
    StockPidRateStage,
)
from crazyflie_sim.firmware.variables import VariableTable
from crazyflie_sim.patch_c import link_state as snn_link
from crazyflie_sim.patch_c.failsafe import DEFAULT_LAND_MS, Failsafe
from crazyflie_sim.patch_c.link_state import AXIS_PITCH, AXIS_ROLL, AXIS_YAW, SnnLink, SnnLinkConfig
from neurocf_common.protocols import appstream
from neurocf_common.protocols import uart as wire

INT16_MAX = 32767
_F32 = struct.Struct("<f")
_F32X3 = struct.Struct("<3f")
_F32X6 = struct.Struct("<6f")
_REQUEST_BODY = struct.Struct("<BBBB6h")
_REPLY_BODY = struct.Struct("<BB9h")  # seq, status, terms (after sync and header)
_CRC = struct.Struct("<H")
_REQUEST_HDR = (wire.VERSION << 4) | wire.TYPE_REQUEST
_REPLY_HDR = (wire.VERSION << 4) | wire.TYPE_REPLY
_FLOWN_BY = tuple(tuple(SOURCE_SNN if mask & (1 << k) else SOURCE_PID for k in range(3)) for mask in range(8))


def f32(x: float) -> float:
    """Round to the nearest float32 (the C cast; out of range -> +-inf)."""
    try:
        return _F32.unpack(_F32.pack(x))[0]
    except OverflowError:
        return math.copysign(math.inf, x)


def rate_to_wire(deg_per_s: float) -> int:
    """``cfdeck_rate_to_wire``: the float32 product by 10, NaN -> 0, saturate, round half to even."""
    v = f32(f32(deg_per_s) * 10.0)  # exact: a 24-bit mantissa times 10 fits a double
    if v != v:
        return 0
    if v >= 32767.0:
        return 32767
    if v <= -32768.0:
        return -32768
    return round(v)  # Python rounds half to even, as cfdeck_sat_i16


def hook_inputs(setpoint, measured):
    """The hook's float arguments (setpoint and measured rates as float32) and ``setpoint - measured``
    in float32, each rounding done for all values in one ``struct`` call."""
    try:
        values = _F32X6.unpack(_F32X6.pack(*setpoint, *measured))
        sp, meas = values[:3], values[3:]
        error = _F32X3.unpack(_F32X3.pack(sp[0] - meas[0], sp[1] - meas[1], sp[2] - meas[2]))
    except OverflowError:
        sp = tuple(f32(v) for v in setpoint)
        meas = tuple(f32(v) for v in measured)
        error = tuple(f32(a - b) for a, b in zip(sp, meas, strict=True))
    return sp, meas, error


def wire_rates(setpoint32, measured32) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """``cfdeck_rate_to_wire`` of float32 setpoints and rates, six at a time (same bits as
    ``rate_to_wire``: the float32 products in one ``struct`` call, then round half to even)."""
    s0, s1, s2 = setpoint32
    m0, m1, m2 = measured32
    try:
        v = _F32X6.unpack(_F32X6.pack(s0 * 10.0, s1 * 10.0, s2 * 10.0, m0 * 10.0, m1 * 10.0, m2 * 10.0))
    except OverflowError:
        v = None
    lo, hi = -32768.0, 32767.0
    if (
        v is None  # NaN fails the comparisons too: those go the slow way
        or not (lo < v[0] < hi and lo < v[1] < hi and lo < v[2] < hi)
        or not (lo < v[3] < hi and lo < v[4] < hi and lo < v[5] < hi)
    ):
        out = [rate_to_wire(x) for x in (s0, s1, s2, m0, m1, m2)]
        return (out[0], out[1], out[2]), (out[3], out[4], out[5])
    return (round(v[0]), round(v[1]), round(v[2])), (round(v[3]), round(v[4]), round(v[5]))


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (the protocol's): binascii's CRC-CCITT with init 0xFFFF is the same function."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_request(seq: int, armed: bool, setpoint: tuple[int, int, int], measured: tuple[int, int, int]):
    """The 18-byte request frame, byte for byte ``cfdeck_encode_request`` (wire values in 0.1 deg/s)."""
    body = _REQUEST_BODY.pack(
        wire.SYNC, _REQUEST_HDR, seq & 0xFF, wire.FLAG_ARMED if armed else 0, *setpoint, *measured
    )
    return body + _CRC.pack(crc16(body[1:]))


def saturate_truncate(v: float) -> int:
    """``snnSaturate``: NaN -> 0, +-32767, then the C cast truncates toward zero."""
    if v != v:
        return 0
    if v > INT16_MAX:
        return INT16_MAX
    if v < -INT16_MAX:
        return -INT16_MAX
    return int(v)


class DeckPort(Protocol):
    """The Crazyflie's end of the UART to the deck (see snn_deck/bridge.py)."""

    def send(self, frame: bytes, now_us: int) -> None: ...

    def receive(self, now_us: int) -> list[tuple[int, bytes]]: ...

    def close(self) -> None: ...


class ReplyParser:
    """The firmware's reply parser (``cfdeck_parser_feed``, mirrored by ``protocols.uart.FrameParser``)
    with a fast path: a chunk that starts, with nothing buffered, with a complete valid frame is taken
    whole, which is what the byte-wise parser would return for it. Anything else goes byte by byte."""

    def __init__(self) -> None:
        self.slow = wire.FrameParser(wire.TYPE_REPLY)
        self.frames_ok = 0

    @property
    def bad_frames(self) -> int:
        return self.slow.crc_errors + self.slow.header_errors

    def feed(self, data: bytes) -> list[bytes]:
        frames = []
        n = wire.REPLY_LEN
        while data:
            if (
                not self.slow.buf
                and len(data) >= n
                and data[0] == wire.SYNC
                and data[1] == _REPLY_HDR
                and crc16(data[1 : n - 2]) == data[n - 2] | (data[n - 1] << 8)
            ):
                frames.append(data[:n])
                self.frames_ok += 1
                data = data[n:]
                continue
            frame = self.slow.feed_byte(data[0])
            if frame is not None:
                frames.append(frame)
                self.frames_ok += 1
            data = data[1:]
        return frames


@dataclass
class PatchParams:
    """The ``snn_ctl.*`` parameters at their boot values (docs/cf-patch-variables.md)."""

    enable: int = 0
    en_roll: int = 1
    en_pitch: int = 1
    en_yaw: int = 0
    gain: float = 1.0
    torque_max: float = 32767.0
    recover_n: int = 10
    track_err_max: float = 0.0
    track_err_n: int = 25
    stream: int = 0
    land_ms: int = DEFAULT_LAND_MS  # snn_safe.landMs
    safe_arm: int = 0  # snn_safe.arm

    def link_config(self, max_age_us: int) -> SnnLinkConfig:
        """``snnReadParams``: the link's configuration from the parameters."""
        mask = (
            (AXIS_ROLL if self.en_roll else 0)
            | (AXIS_PITCH if self.en_pitch else 0)
            | (AXIS_YAW if self.en_yaw else 0)
        )
        return SnnLinkConfig(
            enable=bool(self.enable),
            axis_mask=mask,
            gain=self.gain,
            torque_limit=self.torque_max,
            recover_after=self.recover_n,
            track_err_max=self.track_err_max,
            track_err_periods=self.track_err_n,
            max_age_us=max_age_us,
        )


class StreamPacker:
    """``snn_stream_push``: two consecutive samples make a packet; a break discards the buffered one."""

    def __init__(self) -> None:
        self.buffered: appstream.StreamSample | None = None
        self.discarded = 0

    def push(self, sample: appstream.StreamSample) -> bytes | None:
        first = self.buffered
        if first is not None and sample.index != (first.index + 1) & 0xFFFF:
            self.discarded += 1
            first = None
        if first is None:
            self.buffered = sample
            return None
        self.buffered = None
        return appstream.encode_packet(first.index, [first, sample])


class SnnPatch:
    """The patch's driver state and rate hook; a ``RateStage`` wrapping the stock rate PID."""

    def __init__(self, stock: StockPidRateStage, stream_sink: Callable[[bytes], None] | None = None) -> None:
        self.stock = stock
        self.params = PatchParams()
        self.link = SnnLink(self.params.link_config(SnnLinkConfig().max_age_us))
        self.safe = Failsafe()
        self._params_dirty = False
        self.port: DeckPort | None = None
        self.parser = ReplyParser()
        self._bad_reported = 0
        self.request_seq = 0
        self.sample_index = 0
        self.stream_sink = stream_sink
        self.packer = StreamPacker()
        self.stream_dropped = 0
        self.tx_dropped = 0  # the simulated TX queue never fills
        # log mirrors (snn_teensy_deck.c)
        self.pid_out = (0, 0, 0)
        self.snn_out = (0, 0, 0)
        self.applied = (0, 0, 0)
        self.active_mask = 0
        self.rtt_log = 0
        self.last_reply_us: int | None = None  # arrival of the newest accepted reply (for tests)
        self._select, self._on_reply = self._fast_calls()

    def _fast_calls(self):
        """``snn_link_select`` and ``snn_link_on_reply`` called directly with their arguments allocated
        once: the same C calls as ``SnnLink.select``/``on_reply`` (whose wrapper allocates arrays and
        result objects per call), for the simulator's hot loop."""
        floats3 = ctypes.c_float * 3
        pid, error, applied = floats3(), floats3(), floats3()
        reply = snn_link._Reply()
        lib, state = self.link._lib, ctypes.byref(self.link._state)
        pid_ref, error_ref, applied_ref = ctypes.byref(pid), ctypes.byref(error), ctypes.byref(applied)
        reply_ref = ctypes.byref(reply)
        c_select, c_on_reply = lib.snn_link_select, lib.snn_link_on_reply

        def select(pid_out, rate_error, armed: bool, now_us: int) -> tuple[int, object]:
            pid[0], pid[1], pid[2] = pid_out
            error[0], error[1], error[2] = rate_error
            mask = c_select(state, pid_ref, error_ref, 1 if armed else 0, now_us, applied_ref)
            return mask, applied

        def on_reply(seq: int, status: int, terms, t_rx_us: int) -> bool:
            """True when the link accepted the reply."""
            reply.seq, reply.status = seq, status
            reply.terms[:] = terms
            return c_on_reply(state, reply_ref, t_rx_us) == snn_link.ReplyVerdict.ACCEPTED

        return select, on_reply

    # ------------------------------------------------------------------ wiring
    def attach(self, port: DeckPort | None) -> DeckPort | None:
        """Connect the UART to a deck (None: unplug it). Returns the previous port (not closed)."""
        previous, self.port = self.port, port
        return previous

    def set_param(self, name: str, value: float | int) -> None:
        """Set one ``snn_ctl`` parameter (field name of PatchParams); the link sees it next period."""
        current = getattr(self.params, name)
        setattr(self.params, name, float(value) if isinstance(current, float) else int(value))
        self._params_dirty = True

    # ------------------------------------------------------------------ the hook
    def reset(self) -> None:
        """The controller resets its PIDs (thrust 0, mode change): only the stock PID has state to reset;
        the link keeps its own (the firmware's hook is not told)."""
        self.stock.reset()

    def _receive(self, now_us: int) -> None:
        link = self.link
        for t_rx, chunk in self.port.receive(now_us):
            for frame in self.parser.feed(chunk):
                seq, status, *terms = _REPLY_BODY.unpack_from(frame, 2)
                if self._on_reply(seq, status, terms, t_rx):  # int16 terms become floats, as (float)
                    self.last_reply_us = t_rx
            bad = self.parser.bad_frames  # a counter only: its order against the replies does not matter
            if bad != self._bad_reported:
                link.on_bad_frames(bad - self._bad_reported)
                self._bad_reported = bad

    def step(self, inp: RateInput) -> RateOutput:
        now_us = round(inp.time_s * 1e6)
        link = self.link
        if self.port is not None:
            self._receive(now_us)
        if self._params_dirty:
            link.config = self.params.link_config(link.config.max_age_us)
            self._params_dirty = False

        # the request first (the controller runs the stock PID before the hook; the order does not
        # change a bit, and the deck gets the request a little earlier)
        armed = inp.thrust_on
        self.request_seq = seq = (self.request_seq + 1) & 0xFF
        sp32, meas32, error = hook_inputs(inp.setpoint_dps, inp.gyro_dps)
        streaming = self.params.stream
        if self.port is not None or streaming:
            setpoint_w, measured_w = wire_rates(sp32, meas32)
        if self.port is not None:
            self.port.send(encode_request(seq, armed, setpoint_w, measured_w), now_us)
        link.on_request_sent(seq, now_us)

        stock = self.stock.step(inp)
        pid = stock.torque
        mask, out = self._select(pid, error, armed, now_us)
        applied = (saturate_truncate(out[0]), saturate_truncate(out[1]), saturate_truncate(out[2]))
        self.pid_out, self.applied, self.active_mask = pid, applied, mask
        rtt = link.rtt_us
        self.rtt_log = rtt if rtt <= 0xFFFF else 0xFFFF
        torque = link.snn_torque
        self.snn_out = (
            saturate_truncate(torque[0]),
            saturate_truncate(torque[1]),
            saturate_truncate(torque[2]),
        )

        index = self.sample_index
        self.sample_index = (index + 1) & 0xFFFF
        if streaming:  # snn_stream_make_sample: the same quantisation as the request's
            sample = appstream.StreamSample(index, bool(armed), mask, setpoint_w, measured_w)
            packet = self.packer.push(sample)
            if packet is not None:
                if self.stream_sink is None:
                    self.stream_dropped += 1
                else:
                    self.stream_sink(packet)
        return RateOutput(applied, _FLOWN_BY[mask], stock.pid_p, stock.pid_i, stock.pid_d, pid)


# ---------------------------------------------------------------------- the variables of the patch
_PARAMS = (  # (name, C type, PatchParams field)
    ("enable", "uint8_t", "enable"),
    ("enRoll", "uint8_t", "en_roll"),
    ("enPitch", "uint8_t", "en_pitch"),
    ("enYaw", "uint8_t", "en_yaw"),
    ("gain", "float", "gain"),
    ("torqueMax", "float", "torque_max"),
    ("recoverN", "uint16_t", "recover_n"),
    ("trackErrMax", "float", "track_err_max"),
    ("trackErrN", "uint16_t", "track_err_n"),
    ("stream", "uint8_t", "stream"),
)
_TERMS = ("rollrate_p", "rollrate_i", "rollrate_d", "pitchrate_p", "pitchrate_i", "pitchrate_d",
          "yawrate_p", "yawrate_i", "yawrate_d")  # fmt: skip
_COUNTERS = (("badFrames", "bad_frames"), ("timeouts", "timeouts"), ("stale", "stale_replies"),
             ("dup", "duplicate_replies"), ("rejected", "rejected"), ("fallbacks", "fallbacks"))  # fmt: skip


def register_variables(table: VariableTable, patch: SnnPatch, controller_in_force=lambda: 1) -> None:
    """Every parameter and log variable of ``cf_firmware_patch/variables.yaml`` with its name and C type."""
    table.add_param("deck", "bcTeensy", "uint8_t", lambda: 1)  # forced on: the driver always initialises
    for name, ctype, field in _PARAMS:
        table.add_param(
            "snn_ctl",
            name,
            ctype,
            lambda field=field: getattr(patch.params, field),
            lambda value, field=field: patch.set_param(field, value),
        )
    link = patch.link
    for k, name in enumerate(_TERMS):
        table.add_log("snn_pid", name, "float", lambda k=k: link.terms[k])
    table.add_log("snn_pid", "status", "uint8_t", lambda: link.deck_status)
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        table.add_log("pid_rate", f"{axis}_output", "int16_t", lambda k=k: patch.pid_out[k])
        table.add_log("pid_rate", f"{axis}_output_snn", "int16_t", lambda k=k: patch.snn_out[k])
    table.add_log("snn_link", "active", "uint8_t", lambda: patch.active_mask)
    table.add_log("snn_link", "status", "uint8_t", lambda: int(link.status))
    for k, name in enumerate(("tauRoll", "tauPitch", "tauYaw")):
        table.add_log("snn_link", name, "int16_t", lambda k=k: patch.applied[k])
    table.add_log("snn_link", "rtt", "uint16_t", lambda: patch.rtt_log)
    for name, key in _COUNTERS:
        table.add_log("snn_link", name, "uint32_t", lambda key=key: link.counters()[key])
    table.add_log("snn_link", "txDrop", "uint32_t", lambda: patch.tx_dropped)
    table.add_log("snn_link", "streamDrop", "uint32_t", lambda: patch.stream_dropped)
    # controllerGetType() after auto-select; the simulator flies only the PID, but reports what was chosen
    table.add_log("snn_link", "ctrl", "uint8_t", controller_in_force)
    table.add_param(
        "snn_safe",
        "landMs",
        "uint16_t",
        lambda: patch.params.land_ms,
        lambda value: setattr(patch.params, "land_ms", int(value) & 0xFFFF),
    )
    table.add_param(
        "snn_safe",
        "arm",
        "uint8_t",
        lambda: patch.params.safe_arm,
        lambda value: setattr(patch.params, "safe_arm", int(value) & 0xFF),
    )
    table.add_log("snn_safe", "state", "uint8_t", lambda: int(patch.safe.state))
