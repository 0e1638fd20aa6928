"""Dashboard tab: link quality, battery, flight state and which controller flies; live plots of the rate
setpoint against the gyro and of the rate controller's P, I and D terms for one axis (keys r, p, y).

The samples arrive at 50 Hz into the telemetry's ring buffer off the UI thread; each ``LiveUpdate`` sets
the app's ``status``, which this pane watches: it shows the status, and, while the tab is shown, redraws
the plots from a snapshot of the buffer at most ``REDRAW_HZ`` times a second (``RedrawLimit``), and when
the tab is shown again."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Static

from groundstation.app_services.live import AXES, GYRO, PID_TERMS, SETPOINT, SNN_TERMS, LinkStatus
from groundstation.tui.pane import Pane
from groundstation.tui.plots import LinePlot, RedrawLimit


def status_text(status: LinkStatus) -> str:
    quality = f"{status.link_quality_percent:.0f} %" if status.link_quality_percent is not None else "n/a"
    latency = f"{status.latency_ms:.1f} ms" if status.latency_ms is not None else "n/a"
    battery = f"{status.battery_v:.2f} V" if status.battery_v is not None else "n/a"
    deck = f"  deck link {status.deck_link}" if status.deck_link else ""
    return (
        f"link {status.state} {status.uri}  quality {quality}  latency {latency}  battery {battery}\n"
        f"state {status.flight_state}  controller {status.controller}{deck}  "
        f"samples {status.samples}  dropped {status.dropped}"
    )


class DashboardPane(Pane):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.axis = "roll"
        self._drawn_total = -1
        self.redraws = 0
        self.limit = RedrawLimit(self, self.redraw)

    def compose(self) -> ComposeResult:
        yield Static(status_text(LinkStatus()), id="dash-status", markup=False)
        with Horizontal(id="dash-plots"):
            yield LinePlot("rate setpoint vs gyro (deg/s): roll", id="plot-rates")
            yield LinePlot("rate PID terms: roll", id="plot-pid")

    def on_mount(self) -> None:
        self.watch(self.app, "status", self._status_changed)

    def _status_changed(self, status: LinkStatus) -> None:
        self.query_one("#dash-status", Static).update(status_text(status))
        if self.is_on_screen:
            self.limit.request()  # redraw() itself draws only while the tab is shown

    def on_show(self) -> None:
        self.limit.request()

    def select_axis(self, axis: str) -> None:
        if axis in AXES:
            self.axis = axis
            self.query_one("#plot-rates", LinePlot).title = f"rate setpoint vs gyro (deg/s): {axis}"
            self.query_one("#plot-pid", LinePlot).title = f"rate controller terms: {axis}"
            self._drawn_total = -1
            self.redraw()

    def redraw(self) -> None:
        telemetry = self.app.telemetry
        if telemetry is None or not self.is_on_screen:
            return
        if telemetry.buffer.total == self._drawn_total:
            return
        self._drawn_total = telemetry.buffer.total
        data = telemetry.buffer.latest()
        t = data["time_s"]
        axis = self.axis
        rates = self.query_one("#plot-rates", LinePlot)
        rates.show(
            t, {k: data[v] for k, v in (("setpoint", SETPOINT[axis]), ("gyro", GYRO[axis])) if v in data}
        )
        terms = {}
        for label, name in zip("PID", PID_TERMS[axis], strict=True):
            if name in data:
                terms[f"PID {label}"] = data[name]
        for label, name in zip("PID", SNN_TERMS[axis], strict=True):
            if name in data:
                terms[f"SNN {label}"] = data[name]
        pid = self.query_one("#plot-pid", LinePlot)
        pid.title = f"rate controller terms: {axis}"  # the stock PID's, and the SNN's where logged
        pid.show(t, terms)
        self.redraws += 1
