"""What the dashboard shows, gathered off the UI thread: telemetry into ring buffers and a status summary.

``DashboardTelemetry`` starts one log configuration (``dashboard_spec``, every variable optional except
the gyro, resolved against the connected Crazyflie's TOC) on a private ``EventBus``, so a flight test
running ``fly_runs`` on the link's own bus never competes with it for events. ``pump()`` (call it from a
worker thread, 10-50 times a second) merges what arrived into the ring buffers and folds the link's
events (state, quality, battery) into a ``LinkStatus``.

Status rules: ``flight_state`` is ``tumbled`` if ``sys.isTumbled``, else ``flying`` if ``sys.isFlying``,
else ``armed`` if ``sys.armed``, else ``on ground``; ``controller`` is ``SNN (roll, pitch)`` from the bits
of ``snn_link.active`` (bit 0 roll, bit 1 pitch, bit 2 yaw) when any is set, else ``PID``, with
``(stock firmware)`` appended when the firmware has no ``snn_link`` group.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from groundstation.app_services.ring import RingBuffer
from groundstation.crazyflie.events import Battery, EventBus, LinkEvent, LinkQuality
from groundstation.telemetry.log_config import LogConfigSpec, LogVariable, ResolvedConfig, resolve
from groundstation.telemetry.session import LogSession
from groundstation.telemetry.toc import toc_from_crazyflie

AXES = ("roll", "pitch", "yaw")
GYRO = {"roll": "gyro.x", "pitch": "gyro.y", "yaw": "gyro.z"}
SETPOINT = {"roll": "controller.rollRate", "pitch": "controller.pitchRate", "yaw": "controller.yawRate"}
PID_TERMS = {axis: tuple(f"pid_rate.{axis}_out{t}" for t in "PID") for axis in AXES}
SNN_TERMS = {axis: tuple(f"snn_pid.{axis}rate_{t}" for t in "pid") for axis in AXES}
STATUS = ("sys.isFlying", "sys.armed", "sys.isTumbled", "snn_link.active", "snn_link.status")
POSITION = tuple(f"stateEstimate.{c}" for c in "xyz") + tuple(f"ctrltarget.{c}" for c in "xyz")
DASHBOARD_PERIOD_MS = 20  # 50 Hz into the buffers; the plots redraw at 10 Hz
HISTORY_S = 10.0
LINK_STATUS_NAMES = {
    0: "no deck",
    1: "OK",
    2: "timeout",
    3: "recovering",
    4: "bad data",
    5: "deck idle",
    6: "tracking trip",
}


def dashboard_spec(period_ms: int = DASHBOARD_PERIOD_MS) -> LogConfigSpec:
    """The dashboard's log configuration: the gyro leads (it exists on every firmware), the rest optional."""
    required = [LogVariable(GYRO[a]) for a in AXES]
    optional = [SETPOINT[a] for a in AXES]
    optional += [n for a in AXES for n in PID_TERMS[a]] + [n for a in AXES for n in SNN_TERMS[a]]
    optional += list(STATUS) + list(POSITION)
    variables = tuple(required + [LogVariable(n, optional=True) for n in optional])
    return LogConfigSpec("dashboard", period_ms, variables, source="the dashboard's log configuration")


def flight_state(values: dict[str, float]) -> str:
    def flag(name: str) -> bool:
        value = values.get(name, math.nan)
        return not math.isnan(value) and value != 0

    if flag("sys.isTumbled"):
        return "tumbled"
    if flag("sys.isFlying"):
        return "flying"
    if flag("sys.armed"):
        return "armed"
    if all(math.isnan(values.get(n, math.nan)) for n in ("sys.isFlying", "sys.armed")):
        return "unknown"
    return "on ground"


def controller_label(values: dict[str, float], has_snn_link: bool) -> str:
    if not has_snn_link:
        return "PID (stock firmware)"
    active = values.get("snn_link.active", math.nan)
    if math.isnan(active) or int(active) == 0:
        return "PID"
    axes = [a for bit, a in enumerate(AXES) if int(active) & (1 << bit)]
    return f"SNN ({', '.join(axes)})"


@dataclass(frozen=True)
class LinkStatus:
    uri: str = ""
    state: str = "disconnected"
    message: str = ""
    link_quality_percent: float | None = None
    latency_ms: float | None = None
    battery_v: float | None = None
    flight_state: str = "unknown"
    controller: str = "unknown"
    deck_link: str = ""
    samples: int = 0
    dropped: int = 0
    notes: tuple[str, ...] = field(default=())


def fold_link_event(status: LinkStatus, event: object) -> LinkStatus:
    """The status after one event of the link's bus (pure)."""
    if isinstance(event, LinkEvent):
        return replace(status, state=event.state, message=event.message)
    if isinstance(event, LinkQuality):
        return replace(
            status,
            link_quality_percent=event.percent if event.percent is not None else status.link_quality_percent,
            latency_ms=event.latency_ms if event.latency_ms is not None else status.latency_ms,
        )
    if isinstance(event, Battery):
        return replace(status, battery_v=event.volts)
    return status


class DashboardTelemetry:
    """The dashboard's log session, its ring buffers and the link status (see the module docstring)."""

    def __init__(self, link, history_s: float = HISTORY_S, period_ms: int = DASHBOARD_PERIOD_MS) -> None:
        self.link = link
        toc = toc_from_crazyflie(link.cf)
        self.resolved: ResolvedConfig = resolve(dashboard_spec(period_ms), toc)
        logged = {name for block in self.resolved.blocks for name, _ in block.variables}
        self.has_snn_link = "snn_link.active" in logged
        self.logged = logged
        capacity = max(2, int(history_s * 1000 / period_ms))
        channels = ("time_s",) + tuple(sorted(logged))
        self.buffer = RingBuffer(channels, capacity)
        self.session = LogSession(link.cf, self.resolved, EventBus())
        self.status = LinkStatus(uri=link.uri, state="connected", notes=self.resolved.notes)
        self.latest: dict[str, float] = {}
        self.errors: list[str] = []
        self._t0_ms: int | None = None
        self.follow_link_bus = True  # off while a flight test drains the link's bus itself

    def start(self) -> None:
        self.session.start()
        self.link.start_battery()

    def pump(self) -> tuple[LinkStatus, int, list[object]]:
        """Merge what arrived: (status, new samples, the link's events taken from its bus)."""
        samples = self.session.pump()
        for sample in samples:
            if self._t0_ms is None:
                self._t0_ms = sample.time_ms
            row = dict(sample.values)
            row["time_s"] = (sample.time_ms - self._t0_ms) / 1000.0
            self.buffer.append(row)
        if samples:
            self.latest = dict(samples[-1].values)
        new_errors = self.session.errors[len(self.errors) :]
        self.errors.extend(new_errors)
        events = self.link.bus.drain() if self.follow_link_bus else []
        status = self.status
        for event in events:
            status = fold_link_event(status, event)
        counters = self.session.merger.counters.values()
        deck = self.latest.get("snn_link.status", math.nan)
        self.status = replace(
            status,
            flight_state=flight_state(self.latest),
            controller=controller_label(self.latest, self.has_snn_link),
            deck_link="" if math.isnan(deck) else LINK_STATUS_NAMES.get(int(deck), f"status {int(deck)}"),
            samples=self.buffer.total,
            dropped=sum(c.dropped for c in counters),
        )
        return self.status, len(samples), events

    def stop(self) -> None:
        self.session.stop()
