"""Flight tests tab: sequence and controller, the pre-flight checklist, fly (``fly_runs``, the CLI's own
function) in a worker with a big abort (button, and space from anywhere while flying), a live plot of the
position against the targets, the results table of every run flown this session (SNN against PID) and
the path of the saved report figure."""

from __future__ import annotations

import time
from pathlib import Path

from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Button, Checkbox, Input, ProgressBar, Select, Static

from groundstation.app_services.live import LinkStatus
from groundstation.app_services.preflight import checklist, has_controller_switch, ready
from groundstation.flight.fly import FlyOptions, fly_runs
from groundstation.flight.metrics import find_step
from groundstation.flight.report import format_text, plot, report
from groundstation.flight.sequence import CONTROLLERS, Sequence, load_sequence, sequence_names
from groundstation.tui.messages import TaskProgress
from groundstation.tui.pane import Pane
from groundstation.tui.plots import LinePlot, RedrawLimit
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError

POSITIONS = (("x", "stateEstimate.x", "ctrltarget.x"), ("z", "stateEstimate.z", "ctrltarget.z"))


class FlightPane(Pane):
    """The checklist follows the app's ``status`` and the choices as they change; the position plot
    redraws while the tab is shown, at most ``REDRAW_HZ`` times a second."""

    TASKS = ("fly",)

    class Landed(Message, bubble=False):
        """The flight worker is done flying (with or without traces: ``Flown`` follows if it has any)."""

    class Flown(Message, bubble=False):
        def __init__(self, traces: list, out: Path) -> None:
            super().__init__()
            self.traces = traces
            self.out = out

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.traces: list = []
        self.cancel: CancelToken | None = None  # the flight's abort (lands); None: no flight started
        self.cut = CancelToken()  # the second abort: motors cut at any height
        self.last_result: dict | None = None
        self.plot_path: Path | None = None
        self.worker = None  # the flight's worker: quitting waits for it to land
        self.limit = RedrawLimit(self, self.redraw)
        self._chosen: Sequence | None = None  # the sequence chosen now, or None with the reason why not
        self._chosen_problem = "no sequence chosen yet"
        self._checklist_text = ""

    def compose(self) -> ComposeResult:
        names = sequence_names()
        with Horizontal(id="flight-choices"):
            yield Select(
                [(n, n) for n in names], value="hover" if "hover" in names else names[0], id="sequence"
            )
            yield Select(
                [(c.upper(), c) for c in CONTROLLERS], value="pid", id="controller", allow_blank=False
            )
            yield Input(placeholder="or a sequence YAML file", id="sequence-file")
            yield Input("1", id="runs", placeholder="runs")
            yield Checkbox("flight area clear", id="area-clear")
            yield Button("Fly [F9]", id="fly-button", variant="success")
        yield Button("ABORT  (space or escape)", id="abort-button", variant="error")
        with Horizontal(id="flight-body"):
            with Vertical(id="flight-left"):
                yield Static("", id="checklist", markup=False)
                yield ProgressBar(total=1.0, id="flight-progress", show_eta=False)
                yield Static("no runs yet", id="flight-results", markup=False)
            yield LinePlot("position (m) against target", id="plot-position")

    def on_mount(self) -> None:
        self._choose_sequence()
        self.watch(self.app, "status", self._status_changed)

    def _status_changed(self, _status: LinkStatus) -> None:
        self.update_checklist()
        if self.is_on_screen:
            self.limit.request()  # redraw() itself draws only while the tab is shown

    def on_show(self) -> None:
        self.limit.request()

    def _sequence(self) -> Sequence:
        path = self.query_one("#sequence-file", Input).value.strip()
        return load_sequence(path or str(self.query_one("#sequence", Select).value))

    @on(Select.Changed, "#sequence")
    @on(Input.Changed, "#sequence-file")
    def _choose_sequence(self) -> None:
        try:
            self._chosen, self._chosen_problem = self._sequence(), ""
        except UserFacingError as exc:
            self._chosen, self._chosen_problem = None, str(exc)
        self.update_checklist()

    def _controller(self) -> str:
        return str(self.query_one("#controller", Select).value)

    def items(self, sequence: Sequence):
        area = self.query_one("#area-clear", Checkbox).value
        switch = has_controller_switch(self.app.link)
        return checklist(self.app.status, sequence, self._controller(), switch, area)

    @on(Select.Changed, "#controller")
    @on(Checkbox.Changed, "#area-clear")
    def update_checklist(self) -> None:
        if self._chosen is None:
            text = f"sequence: {self._chosen_problem}"
        else:
            lines = ["Pre-flight checklist"] + [
                f"  [{'x' if i.ok else ' '}] {i.label} ({i.detail})" for i in self.items(self._chosen)
            ]
            text = "\n".join(lines)
        if text != self._checklist_text:
            self._checklist_text = text
            self.query_one("#checklist", Static).update(text)

    @on(Button.Pressed, "#fly-button")
    def _fly_pressed(self) -> None:
        self.start()

    @on(Button.Pressed, "#abort-button")
    def _abort_pressed(self) -> None:
        self.abort()

    def start(self) -> None:
        link = self.app.require_link("fly")
        if link is None:
            return
        if self.app.flight_active.is_set():
            self.report("a flight test is already running", "warning")
            return
        try:
            sequence = self._sequence()  # read again: the file may have changed since it was chosen
            items = self.items(sequence)
            runs = int(self.query_one("#runs", Input).value or "1")
            if runs < 1:
                raise ValueError
        except ValueError:
            self.report("fly: runs must be a whole number of at least 1", "error")
            return
        except UserFacingError as exc:
            self.report(f"fly: {exc}", "error")
            return
        if not ready(items):
            missing = ", ".join(i.label for i in items if not i.ok)
            self.report(f"fly: the pre-flight checklist is not complete: {missing}", "error")
            return
        out = (
            self.app.data_root
            / "flights"
            / time.strftime(f"%Y%m%d-%H%M%S-{sequence.name}-{self._controller()}")
        )
        options = FlyOptions(controller=self._controller(), runs=runs, out_dir=out)
        self.cancel, self.cut = CancelToken(), CancelToken()
        self.app.flight_active.set()
        self.app.set_focus(None)  # so space reaches the abort binding (a text field would take it)
        self.app.refresh_bindings()  # the footer shows the abort key while flying
        self.report(f"flying {sequence.name} with the {options.controller.upper()}, {runs} run(s) -> {out}")
        self.worker = self._fly(link, sequence, options)

    @work(thread=True, name="fly", group="fly", exit_on_error=False)
    def _fly(self, link, sequence: Sequence, options: FlyOptions) -> None:
        try:
            traces, notes = fly_runs(
                link,
                sequence,
                options,
                lambda e: self.post_message(TaskProgress(e)),
                self.cancel,
                self.cut,
                simulator=self.app.simulator,
            )
        finally:
            self.app.flight_active.clear()
            self.post_message(self.Landed())
        for note in notes:
            self.report(f"fly: {note}")
        self.post_message(self.Flown(traces, options.out_dir))

    @on(Landed)
    def _landed(self) -> None:
        self.app.refresh_bindings()  # the abort key leaves the footer

    @property
    def busy(self) -> bool:
        """A flight worker has not finished (the Crazyflie may be in the air)."""
        return self.worker is not None and not self.worker.is_finished

    def abort(self) -> None:
        if self.cancel is None or not self.busy:
            self.report("abort: no flight is running")
            return
        if not self.cancel.cancelled:
            self.cancel.cancel("operator abort")
            self.report("ABORT: landing now (abort again to stop the motors)", "warning")
        else:
            self.cut.cancel("operator abort, twice")
            self.report("ABORT again: motors cut", "warning")

    def land_now(self) -> None:
        """Abort the flight once (it lands); a flight that was already aborted is left as it is."""
        if self.cancel is not None:
            self.cancel.cancel("quitting")

    def progress(self, event) -> None:
        bar = self.query_one("#flight-progress", ProgressBar)
        bar.update(total=1.0, progress=event.fraction or 0.0)

    @on(Flown)
    def finished(self, message: Flown) -> None:
        traces, out = message.traces, message.out
        self.traces.extend(traces)
        failed = sum(t.failed for t in traces)
        self.query_one("#flight-results", Static).update(self._results_text(traces, out))
        self.report(f"flight test finished: {len(traces)} run(s), {failed} failed")

    def _results_text(self, traces: list, out: Path) -> str:
        # a run of a sequence without a step (hover) has nothing to measure: counted, not in the table
        measurable = [t for t in self.traces if _has_step(t)]
        if not measurable:
            return f"runs this session: {len(self.traces)}, none with a step to measure (fly paper-step)"
        try:
            self.last_result = report(measurable)
        except UserFacingError as exc:
            return str(exc)
        text = format_text(self.last_result) if self.last_result.get("axes") else "no measurable step"
        flown = [t for t in measurable if not t.failed]
        if flown and self.last_result.get("axes"):
            try:
                self.plot_path = plot(measurable, out / "report.png")
                text += f"\n\nplot saved: {self.plot_path}"
            except UserFacingError as exc:
                self.report(f"report plot: {exc}", "error")
        unmeasured = len(self.traces) - len(measurable)
        without = f" ({unmeasured} without a step, not in the table)" if unmeasured else ""
        failed = sum(t.failed for t in traces)
        this_test = f"this test: {len(traces)} ({failed} failed) in {out}"
        return f"{text}\nruns this session: {len(self.traces)}{without}; {this_test}"

    def redraw(self) -> None:
        telemetry = self.app.telemetry
        if telemetry is None or not self.is_on_screen:
            return
        data = telemetry.buffer.latest()
        series = {}
        for axis, measured, target in POSITIONS:
            if measured in data:
                series[axis] = data[measured]
            if target in data:
                series[f"{axis} target"] = data[target]
        self.query_one("#plot-position", LinePlot).show(data["time_s"], series)


def _has_step(trace) -> bool:
    """Whether the run holds a step the report can measure (``find_step`` accepts it)."""
    try:
        find_step(trace)
    except UserFacingError:
        return False
    return True
