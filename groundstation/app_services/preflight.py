"""The pre-flight checklist: what must hold before a flight test starts, from the link status, the
firmware's parameters and the operator's confirmation. Pure: ``checklist(...)`` returns the items; the
flight starts only when ``ready(items)``."""

from __future__ import annotations

from dataclasses import dataclass

from groundstation.app_services.live import LinkStatus
from groundstation.crazyflie.params import has_param
from groundstation.flight.controller import CONTROLLER_PARAM
from groundstation.flight.sequence import Sequence

MIN_TAKEOFF_BATTERY_V = 3.7  # a full 1S LiPo rests at 4.2 V; under 3.7 V a test run would hit the floor


@dataclass(frozen=True)
class CheckItem:
    label: str
    ok: bool
    detail: str = ""


def checklist(
    status: LinkStatus,
    sequence: Sequence,
    controller: str,
    has_controller_switch: bool,
    area_clear: bool,
) -> list[CheckItem]:
    battery = status.battery_v
    items = [
        CheckItem("link up", status.state == "connected", status.uri or "not connected"),
        CheckItem(
            f"battery at least {MIN_TAKEOFF_BATTERY_V:.1f} V",
            battery is not None and battery >= MIN_TAKEOFF_BATTERY_V,
            "unknown" if battery is None else f"{battery:.2f} V",
        ),
        CheckItem(
            "on the ground, not tumbled",
            status.flight_state in ("on ground", "armed"),
            status.flight_state,
        ),
        CheckItem(
            "the firmware can switch to the SNN" if controller == "snn" else "stock PID available",
            has_controller_switch or controller == "pid",
            "snn_ctl.enable present" if has_controller_switch else "no snn_ctl.enable (unpatched firmware)",
        ),
        CheckItem(
            "position source available",
            sequence.position_source != "sim" or status.uri.startswith("sim://"),
            sequence.position_source,
        ),
        CheckItem("flight area clear (operator)", area_clear, "tick the box when it is"),
    ]
    return items


def has_controller_switch(link) -> bool:
    """Whether the firmware on ``link`` can switch to the SNN (the patch's ``snn_ctl.enable``); False with
    no link."""
    return link is not None and has_param(link.cf, CONTROLLER_PARAM)


def ready(items: list[CheckItem]) -> bool:
    return all(item.ok for item in items)
