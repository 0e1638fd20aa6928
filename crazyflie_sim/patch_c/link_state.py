"""The firmware patch's SNN link state machine, loaded from ``cf_firmware_patch/build/libsnnlink.so``.

This is the exact C code the Crazyflie runs (``cf_firmware_patch/src/snn_link.c``) to decide, every
rate-loop period, whether the SNN deck's torques or the stock rate PID's drive the mixer; the rules
(freshness by sequence number and arrival time, fallback within two periods, recovery after
``recover_after`` good replies, tracking monitor) are in ``cf_firmware_patch/src/snn_link.h``.

Per period the simulator calls, in this order::

    link.on_request_sent(seq, now_us)        # the request with this period's rates went out
    sel = link.select(pid_out, rate_error, armed, now_us)
    # apply sel.applied; sel.active_mask says which axes the SNN drove

and ``link.on_reply(...)`` whenever a reply frame from the (simulated) deck is complete. Build the
library with ``make -C cf_firmware_patch host`` (the project's setup does).
"""

from __future__ import annotations

import ctypes
import enum
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from crazyflie_sim.patch_c.loader import load_checked_library
from neurocf_common.paths import SNN_LINK_LIBRARY

DEFAULT_LIBRARY = SNN_LINK_LIBRARY

AXES = 3
TERMS = 9
AXIS_ROLL, AXIS_PITCH, AXIS_YAW = 0x01, 0x02, 0x04


class LinkStatus(enum.IntEnum):
    """snn_link_status_t (logged as ``snn_link.status``)."""

    NO_DECK = 0
    OK = 1
    TIMEOUT = 2
    RECOVERING = 3
    BAD_DATA = 4
    DECK_IDLE = 5
    TRACKING = 6
    NOT_PID = 7  # the controller in force is not the PID: the SNN, a hook in the PID, never drives


class ReplyVerdict(enum.IntEnum):
    """snn_reply_verdict_t: what the link did with a reply."""

    ACCEPTED = 0
    STALE = 1
    DUPLICATE = 2


class _Config(ctypes.Structure):
    _fields_ = [
        ("enable", ctypes.c_uint8),
        ("axis_mask", ctypes.c_uint8),
        ("gain", ctypes.c_float),
        ("torque_limit", ctypes.c_float),
        ("recover_after", ctypes.c_uint16),
        ("track_err_max", ctypes.c_float),
        ("track_err_periods", ctypes.c_uint16),
        ("max_age_us", ctypes.c_uint32),
    ]


class _Reply(ctypes.Structure):
    _fields_ = [("seq", ctypes.c_uint8), ("status", ctypes.c_uint8), ("terms", ctypes.c_float * TERMS)]


class _Link(ctypes.Structure):
    _fields_ = [
        ("cfg", _Config),
        ("cur_seq", ctypes.c_uint8),
        ("prev_seq", ctypes.c_uint8),
        ("cur_sent_us", ctypes.c_uint64),
        ("prev_sent_us", ctypes.c_uint64),
        ("cur_answered", ctypes.c_uint8),
        ("prev_answered", ctypes.c_uint8),
        ("requests_sent", ctypes.c_uint8),
        ("have_reply", ctypes.c_uint8),
        ("reply", _Reply),
        ("reply_rx_us", ctypes.c_uint64),
        ("ever_seen", ctypes.c_uint8),
        ("good_streak", ctypes.c_uint16),
        ("track_over", ctypes.c_uint16),
        ("track_tripped", ctypes.c_uint8),
        ("snn_torque", ctypes.c_float * AXES),
        ("terms", ctypes.c_float * TERMS),
        ("applied", ctypes.c_float * AXES),
        ("active_mask", ctypes.c_uint8),
        ("status", ctypes.c_uint8),
        ("deck_status", ctypes.c_uint8),
        ("rtt_us", ctypes.c_uint32),
        ("bad_frames", ctypes.c_uint32),
        ("timeouts", ctypes.c_uint32),
        ("stale_replies", ctypes.c_uint32),
        ("duplicate_replies", ctypes.c_uint32),
        ("rejected", ctypes.c_uint32),
        ("fallbacks", ctypes.c_uint32),
    ]


@dataclass(frozen=True)
class SnnLinkConfig:
    """snn_link_config_t; the defaults are the firmware's (``snn_ctl.*`` parameters)."""

    enable: bool = False
    axis_mask: int = AXIS_ROLL | AXIS_PITCH
    gain: float = 1.0
    torque_limit: float = 32767.0
    recover_after: int = 10
    track_err_max: float = 0.0
    track_err_periods: int = 25
    max_age_us: int = 4000

    def _to_c(self) -> _Config:
        if not 0 <= self.axis_mask <= 7:
            raise ValueError(f"axis_mask must be 0..7 (bit 0 roll, 1 pitch, 2 yaw), got {self.axis_mask}")
        for name in ("recover_after", "track_err_periods"):
            value = getattr(self, name)
            if not 0 <= value <= 0xFFFF:
                raise ValueError(f"{name} must be 0..65535, got {value}")
        if not 0 <= self.max_age_us <= 0xFFFFFFFF:
            raise ValueError(f"max_age_us must fit in 32 bits, got {self.max_age_us}")
        return _Config(
            int(bool(self.enable)),
            self.axis_mask,
            self.gain,
            self.torque_limit,
            self.recover_after,
            self.track_err_max,
            self.track_err_periods,
            self.max_age_us,
        )


@dataclass(frozen=True)
class Selection:
    """The outcome of one period's ``select``."""

    applied: tuple[float, float, float]
    active_mask: int
    status: LinkStatus


class SnnLinkLibraryError(RuntimeError):
    """libsnnlink.so is missing or does not match this wrapper."""


def _load(path: Path) -> ctypes.CDLL:
    lib = load_checked_library(
        path, _Link, "snn_link_sizeof", SnnLinkLibraryError, "crazyflie_sim/patch_c/link_state.py"
    )
    link_p = ctypes.POINTER(_Link)
    lib.snn_link_init.argtypes = [link_p, ctypes.POINTER(_Config)]
    lib.snn_link_init.restype = None
    lib.snn_link_on_request_sent.argtypes = [link_p, ctypes.c_uint8, ctypes.c_uint64]
    lib.snn_link_on_request_sent.restype = None
    lib.snn_link_on_reply.argtypes = [link_p, ctypes.POINTER(_Reply), ctypes.c_uint64]
    lib.snn_link_on_reply.restype = ctypes.c_int
    lib.snn_link_on_bad_frames.argtypes = [link_p, ctypes.c_uint32]
    lib.snn_link_on_bad_frames.restype = None
    floats3 = ctypes.c_float * AXES
    lib.snn_link_select.argtypes = [
        link_p,
        ctypes.POINTER(floats3),
        ctypes.POINTER(floats3),
        ctypes.c_uint8,
        ctypes.c_uint64,
        ctypes.POINTER(floats3),
    ]
    lib.snn_link_select.restype = ctypes.c_uint8
    lib.snn_link_note_controller.argtypes = [link_p, ctypes.c_uint8]
    lib.snn_link_note_controller.restype = None
    return lib


class SnnLink:
    """One Crazyflie's link state; a thin wrapper, all logic is in the C library."""

    def __init__(self, config: SnnLinkConfig | None = None, library: Path = DEFAULT_LIBRARY) -> None:
        self._lib = _load(Path(library))
        self._state = _Link()
        cfg = (config or SnnLinkConfig())._to_c()
        self._lib.snn_link_init(ctypes.byref(self._state), ctypes.byref(cfg))

    @property
    def config(self) -> SnnLinkConfig:
        c = self._state.cfg
        return SnnLinkConfig(
            bool(c.enable),
            c.axis_mask,
            c.gain,
            c.torque_limit,
            c.recover_after,
            c.track_err_max,
            c.track_err_periods,
            c.max_age_us,
        )

    @config.setter
    def config(self, value: SnnLinkConfig) -> None:
        # The firmware rereads its parameters every period; so may the simulator.
        self._state.cfg = value._to_c()

    def on_request_sent(self, seq: int, now_us: int) -> None:
        self._lib.snn_link_on_request_sent(ctypes.byref(self._state), seq & 0xFF, now_us)

    def on_reply(self, seq: int, status: int, terms: Sequence[float], now_us: int) -> ReplyVerdict:
        if len(terms) != TERMS:
            raise ValueError(
                f"a reply has {TERMS} terms (roll P I D, pitch P I D, yaw P I D), got {len(terms)}"
            )
        reply = _Reply(seq & 0xFF, status & 0xFF, (ctypes.c_float * TERMS)(*terms))
        return ReplyVerdict(
            self._lib.snn_link_on_reply(ctypes.byref(self._state), ctypes.byref(reply), now_us)
        )

    def on_bad_frames(self, count: int) -> None:
        self._lib.snn_link_on_bad_frames(ctypes.byref(self._state), count)

    def select(
        self, pid_out: Sequence[float], rate_error: Sequence[float], armed: bool, now_us: int
    ) -> Selection:
        floats3 = ctypes.c_float * AXES
        applied = floats3()
        mask = self._lib.snn_link_select(
            ctypes.byref(self._state),
            ctypes.byref(floats3(*pid_out)),
            ctypes.byref(floats3(*rate_error)),
            int(bool(armed)),
            now_us,
            ctypes.byref(applied),
        )
        return Selection((applied[0], applied[1], applied[2]), mask, LinkStatus(self._state.status))

    def note_controller(self, is_pid: bool) -> None:
        """The driver's 20 ms controller check: with another controller in force, status NOT_PID and no
        active axis (the rate hook is not called then)."""
        self._lib.snn_link_note_controller(ctypes.byref(self._state), 1 if is_pid else 0)

    # Read-only views of what the firmware logs (docs/cf-patch-variables.md).
    @property
    def status(self) -> LinkStatus:
        return LinkStatus(self._state.status)

    @property
    def active_mask(self) -> int:
        return self._state.active_mask

    @property
    def terms(self) -> tuple[float, ...]:
        return tuple(self._state.terms)

    @property
    def snn_torque(self) -> tuple[float, float, float]:
        t = self._state.snn_torque
        return (t[0], t[1], t[2])

    @property
    def deck_status(self) -> int:
        return self._state.deck_status

    @property
    def rtt_us(self) -> int:
        return self._state.rtt_us

    def counters(self) -> dict[str, int]:
        s = self._state
        return {
            "bad_frames": s.bad_frames,
            "timeouts": s.timeouts,
            "stale_replies": s.stale_replies,
            "duplicate_replies": s.duplicate_replies,
            "rejected": s.rejected,
            "fallbacks": s.fallbacks,
        }
