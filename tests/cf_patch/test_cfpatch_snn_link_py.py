"""crazyflie_sim.patch_c.link_state: the ctypes wrapper runs the firmware's own state machine."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from crazyflie_sim.patch_c.link_state import (
    AXIS_PITCH,
    AXIS_ROLL,
    AXIS_YAW,
    LinkStatus,
    ReplyVerdict,
    SnnLink,
    SnnLinkConfig,
    SnnLinkLibraryError,
)

PERIOD = 2000
TERMS = [100.0, 10.0, 1.0, 200.0, 20.0, 2.0, 300.0, 30.0, 3.0]
PID = (-1.0, -2.0, -3.0)


def run_periods(link: SnnLink, start: int, count: int, answer: bool = True, latency: int = 700) -> list:
    """Periods start..start+count-1 with a deck that answers each request after `latency` us."""
    selections = []
    for n in range(start, start + count):
        now = n * PERIOD
        link.on_request_sent(n, now)
        selections.append(link.select(PID, (0.0, 0.0, 0.0), True, now))
        if answer:
            assert link.on_reply(n, 0x01, TERMS, now + latency) == ReplyVerdict.ACCEPTED
    return selections


def test_recover_then_drive_then_fall_back_within_two_periods(host_build: Path) -> None:
    link = SnnLink(SnnLinkConfig(enable=True, recover_after=5), library=host_build / "libsnnlink.so")
    assert link.status == LinkStatus.NO_DECK
    sel = run_periods(link, 0, 10)
    assert [s.active_mask != 0 for s in sel] == [False] * 5 + [True] * 5
    assert sel[-1].applied == (111.0, 222.0, PID[2])  # yaw stays on the PID by default
    assert sel[-1].status == LinkStatus.OK and link.rtt_us == 700
    sel = run_periods(link, 10, 3, answer=False)
    assert [s.active_mask for s in sel] == [AXIS_ROLL | AXIS_PITCH, 0, 0]
    assert sel[1].applied == PID and sel[1].status == LinkStatus.TIMEOUT
    assert link.counters()["fallbacks"] == 1


def test_nan_torque_rejected_and_yaw_enable(host_build: Path) -> None:
    cfg = SnnLinkConfig(enable=True, recover_after=1, axis_mask=AXIS_ROLL | AXIS_PITCH | AXIS_YAW)
    link = SnnLink(cfg, library=host_build / "libsnnlink.so")
    link.on_request_sent(1, 0)
    link.on_reply(1, 0x01, TERMS, 500)
    link.on_request_sent(2, PERIOD)
    assert link.select(PID, (0, 0, 0), True, PERIOD).applied == (111.0, 222.0, 333.0)
    link.on_reply(2, 0x01, [math.nan] + TERMS[1:], PERIOD + 500)
    link.on_request_sent(3, 2 * PERIOD)
    sel = link.select(PID, (0, 0, 0), True, 2 * PERIOD)
    assert sel.active_mask == 0 and sel.applied == PID and sel.status == LinkStatus.BAD_DATA
    assert link.counters()["rejected"] == 1


def test_late_and_duplicate_replies(host_build: Path) -> None:
    link = SnnLink(SnnLinkConfig(enable=True), library=host_build / "libsnnlink.so")
    link.on_request_sent(7, 0)
    assert link.on_reply(7, 1, TERMS, 100) == ReplyVerdict.ACCEPTED
    assert link.on_reply(7, 1, TERMS, 200) == ReplyVerdict.DUPLICATE
    link.on_request_sent(8, PERIOD)
    assert link.on_reply(6, 1, TERMS, PERIOD + 100) == ReplyVerdict.STALE


def test_config_round_trip_and_validation(host_build: Path) -> None:
    link = SnnLink(library=host_build / "libsnnlink.so")
    assert link.config == SnnLinkConfig()
    link.config = SnnLinkConfig(enable=True, gain=0.5, axis_mask=AXIS_YAW)
    assert link.config.gain == 0.5 and link.config.axis_mask == AXIS_YAW and link.config.enable
    with pytest.raises(ValueError, match="axis_mask"):
        link.config = SnnLinkConfig(axis_mask=9)
    with pytest.raises(ValueError, match="9 terms"):
        link.on_reply(1, 1, [0.0] * 8, 0)


def test_missing_library_names_the_build_command(tmp_path: Path) -> None:
    with pytest.raises(SnnLinkLibraryError, match="make -C cf_firmware_patch host"):
        SnnLink(library=tmp_path / "libsnnlink.so")
