"""The firmware patch's link-loss failsafe, loaded from ``cf_firmware_patch/build/libsnnfailsafe.so``.

This is the exact C code the Crazyflie runs (``cf_firmware_patch/src/snn_failsafe.c``); the rule is in
``cf_firmware_patch/src/snn_failsafe.h``. Per tick (every ``TICK_MS``, the driver's task period)::

    action = failsafe.step(land_ms, now_us, link_up, flying, height_m, arm)
    if action.land:   # once per loss
        relax the commander's priority, then high-level land to z = 0 over action.duration_s

with ``link_up`` the firmware's ``crtpIsConnected()``: a radio packet from the ground within the last
``RADIO_ACTIVITY_TIMEOUT_S``. The simulated Crazyflie (``crazyflie.py``) supplies the inputs and carries out
the action. Build the library with ``make -C cf_firmware_patch host`` (the project's setup does).
"""

from __future__ import annotations

import ctypes
import enum
from dataclasses import dataclass
from pathlib import Path

from crazyflie_sim.patch_c.loader import load_checked_library
from neurocf_common.paths import SNN_FAILSAFE_LIBRARY

DEFAULT_LIBRARY = SNN_FAILSAFE_LIBRARY
TICK_MS = 20  # SNN_SAFE_PERIOD_MS in snn_teensy_deck.c
DEFAULT_LAND_MS = 500  # SNN_SAFE_DEFAULT_LAND_MS, the snn_safe.landMs parameter at boot
RADIO_ACTIVITY_TIMEOUT_S = 1.0  # CONFIG_RADIO_ACTIVITY_TIMEOUT_MS of crazyflie-firmware 2026.08


class SafeState(enum.IntEnum):
    """snn_safe_state_t (logged as ``snn_safe.state``)."""

    IDLE = 0
    WATCHING = 1
    LANDING = 2
    LANDED_AFTER_LOSS = 3
    UNARMED = 4


class _Safe(ctypes.Structure):
    _fields_ = [
        ("state", ctypes.c_uint8),
        ("timing", ctypes.c_uint8),
        ("down_since_us", ctypes.c_uint64),
        ("landings", ctypes.c_uint32),
        ("last_land_s", ctypes.c_float),
        ("armed", ctypes.c_uint8),
    ]


class _Action(ctypes.Structure):
    _fields_ = [("land", ctypes.c_uint8), ("duration_s", ctypes.c_float)]


@dataclass(frozen=True)
class SafeAction:
    """What one tick asks for: ``land`` (relax the priority, then land over ``duration_s``) or nothing."""

    land: bool
    duration_s: float


class FailsafeLibraryError(RuntimeError):
    """libsnnfailsafe.so is missing or does not match this wrapper."""


def _load(path: Path) -> ctypes.CDLL:
    lib = load_checked_library(
        path, _Safe, "snn_safe_sizeof", FailsafeLibraryError, "crazyflie_sim/patch_c/failsafe.py"
    )
    safe_p = ctypes.POINTER(_Safe)
    lib.snn_safe_init.argtypes = [safe_p]
    lib.snn_safe_init.restype = None
    lib.snn_safe_step.argtypes = [
        safe_p,
        ctypes.c_uint16,
        ctypes.c_uint8,
        ctypes.c_uint64,
        ctypes.c_uint8,
        ctypes.c_uint8,
        ctypes.c_float,
    ]
    lib.snn_safe_step.restype = _Action
    lib.snn_safe_land_duration.argtypes = [ctypes.c_float]
    lib.snn_safe_land_duration.restype = ctypes.c_float
    return lib


class Failsafe:
    """One Crazyflie's failsafe state; a thin wrapper, all logic is in the C library."""

    def __init__(self, library: Path = DEFAULT_LIBRARY) -> None:
        self._lib = _load(Path(library))
        self._state = _Safe()
        self._ref = ctypes.byref(self._state)
        self._lib.snn_safe_init(self._ref)

    def step(
        self, land_ms: int, now_us: int, link_up: bool, flying: bool, height_m: float, arm: bool = False
    ) -> SafeAction:
        """``arm``: the ``snn_safe.arm`` parameter (1 arms every flight; 0: the link in flight arms it)."""
        if not 0 <= land_ms <= 0xFFFF:
            raise ValueError(f"snn_safe.landMs must be 0..65535 ms, got {land_ms}")
        action = self._lib.snn_safe_step(
            self._ref, land_ms, 1 if arm else 0, now_us, 1 if link_up else 0, 1 if flying else 0, height_m
        )
        return SafeAction(bool(action.land), action.duration_s)

    def land_duration(self, height_m: float) -> float:
        """``snn_safe_land_duration``: max(z / 0.4 m/s, 1 s)."""
        return self._lib.snn_safe_land_duration(height_m)

    @property
    def state(self) -> SafeState:
        return SafeState(self._state.state)

    @property
    def landings(self) -> int:
        return self._state.landings
