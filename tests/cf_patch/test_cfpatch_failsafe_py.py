"""The simulator's wrapper of the failsafe library (crazyflie_sim/patch_c/failsafe.py) runs the C rule:
the same timing and durations as the host test, and clear errors for a missing library or bad input."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from crazyflie_sim.patch_c.failsafe import Failsafe, FailsafeLibraryError, SafeState


def test_wrapper_runs_the_c_rule(host_build: Path) -> None:
    safe = Failsafe(library=host_build / "libsnnfailsafe.so")
    assert safe.state == SafeState.IDLE
    # from 2 s after boot: in the first second crtpIsConnected() is no evidence of a link
    assert not safe.step(500, 2_000_000, False, False, 0.0).land and safe.state == SafeState.IDLE
    assert not safe.step(500, 2_020_000, True, True, 0.5).land and safe.state == SafeState.WATCHING
    assert not safe.step(500, 2_040_000, False, True, 0.5).land  # the link goes down here
    assert not safe.step(500, 2_539_999, False, True, 0.5).land
    action = safe.step(500, 2_540_000, False, True, 0.5)
    assert action.land and action.duration_s == pytest.approx(1.25)
    assert safe.state == SafeState.LANDING and safe.landings == 1
    assert not safe.step(500, 2_560_000, False, True, 0.4).land  # once
    safe.step(500, 2_580_000, False, False, 0.0)
    assert safe.state == SafeState.LANDED_AFTER_LOSS
    assert safe.land_duration(2.0) == pytest.approx(5.0) and safe.land_duration(math.nan) == 1.0


def test_wrapper_arms_only_flights_with_a_link_or_arm(host_build: Path) -> None:
    """A flight with no radio link is never landed (state UNARMED); snn_safe.arm = 1 arms it."""
    safe = Failsafe(library=host_build / "libsnnfailsafe.so")
    for t in range(0, 60_000_000, 20_000):
        assert not safe.step(500, t, False, True, 0.5).land
    assert safe.state == SafeState.UNARMED and safe.landings == 0
    safe.step(500, 60_000_000, False, False, 0.0)  # on the ground: the next flight arms anew
    assert not safe.step(500, 60_020_000, False, True, 0.5, arm=True).land
    assert safe.state == SafeState.WATCHING
    assert safe.step(500, 60_520_000, False, True, 0.5).land  # armed for the rest of the flight


def test_missing_library_and_bad_land_ms_are_clear_errors(tmp_path: Path, host_build: Path) -> None:
    with pytest.raises(FailsafeLibraryError, match="make -C cf_firmware_patch host"):
        Failsafe(library=tmp_path / "libsnnfailsafe.so")
    safe = Failsafe(library=host_build / "libsnnfailsafe.so")
    with pytest.raises(ValueError, match="snn_safe.landMs"):
        safe.step(70_000, 0, False, True, 0.5)
