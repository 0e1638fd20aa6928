"""The ground station's Textual app: tabs over the core, the link, and the long tasks in workers.

Threads: cflib calls back on its own threads and the core hands those callbacks over through the link's
``EventBus``. The link lives on one thread worker (``_link_worker``): it connects, posts ``LinkUp(link,
telemetry, session)`` (the app takes both over on the UI thread), pumps the dashboard's
``DashboardTelemetry`` every ``PUMP_PERIOD_S`` posting ``LiveUpdate`` messages, and closes the link when
it is lost or its session token is cancelled (disconnect, quit). ``LiveUpdate`` sets the app's reactive
``status``, which the panes watch. Console text arrives as ``ConsoleText`` messages posted from cflib's
thread; scanning, recording, importing, training, exporting, flashing, uploading and flying each run in a
thread worker (Textual's ``@work``) of their pane and report through messages, which bubble up to the app
(``Report``, ``TaskProgress``) or come back to the pane (its results). The UI thread only reads
snapshots.

Quitting (ctrl+q) never leaves a Crazyflie in the air or a dataset open: a running flight is aborted
(it lands from where it is), a recording is stopped (what arrived is written and the dataset closed) and
a training cancelled (the best model so far is saved); the app shows "landing…" during a flight and exits
once those workers have finished, after at most ``QUIT_LAND_S`` (then a second abort stops the motors,
and the app waits ``QUIT_STOP_S`` more). A second ctrl+q meanwhile stops the motors at once.

Errors: a worker that raises ends in the ERROR state; ``pane.failure_report`` turns a ``UserFacingError``
into its message and any other exception into a line that calls it a bug (its traceback under it in the
Log tab and in the ``logging`` log, the line in ``bugs``); both appear as a notification and in the Log
tab. A bug in the quit worker is left to Textual (the app exits with the traceback): the user asked to
leave.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections.abc import Iterable
from pathlib import Path

from textual import on, work
from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding
from textual.css.query import NoMatches
from textual.reactive import var
from textual.screen import Screen
from textual.widgets import Footer, Header, TabbedContent, TabPane
from textual.worker import Worker, WorkerState

from groundstation.app_services import uri_history
from groundstation.app_services.console import follow_console
from groundstation.app_services.live import DashboardTelemetry, LinkStatus
from groundstation.crazyflie.link import DEFAULT_TIMEOUT_S, Link, connect
from groundstation.crazyflie.simulator_access import SimulatorAccess
from groundstation.tui.actions import ACTIONS, TABS
from groundstation.tui.help_screen import HelpScreen
from groundstation.tui.messages import (
    ConsoleText,
    LinkDown,
    LinkUp,
    LiveUpdate,
    Report,
    TaskProgress,
    WeightsExported,
)
from groundstation.tui.pane import failure_report
from groundstation.tui.panes.connect import ConnectPane
from groundstation.tui.panes.console import ConsolePane
from groundstation.tui.panes.dashboard import DashboardPane
from groundstation.tui.panes.datasets import DatasetsPane
from groundstation.tui.panes.deck import DeckPane
from groundstation.tui.panes.flight import FlightPane
from groundstation.tui.panes.logpane import LogPane
from groundstation.tui.panes.parameters import ParametersPane
from groundstation.tui.panes.training import TrainingPane
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError

logger = logging.getLogger(__name__)

PUMP_PERIOD_S = 0.05
QUIT_LAND_S = 20.0  # the longest a quit waits for a flight to land (and a recording to close)
QUIT_STOP_S = 5.0  # after the motors were stopped
LOST_STATES = ("lost", "disconnected", "failed")


class _ToLogPane(logging.Handler):
    """Warnings of the core and of cflib, as Report messages (posted from whatever thread logged); the
    TUI's own records are left out: it reports what it does itself."""

    def __init__(self, app: App) -> None:
        super().__init__(logging.WARNING)
        self._app = app

    def emit(self, record: logging.LogRecord) -> None:
        if record.name == __package__ or record.name.startswith(f"{__package__}."):
            return
        text = record.getMessage().strip().splitlines()
        if text:
            self._app.post_message(Report(f"{record.name}: {text[0]}", "warning"))


class GroundStationApp(App):
    TITLE = "neuro-crazyflie ground station"
    CSS_PATH = "app.tcss"
    # focus starts on the Connect button, not the URI field, so Enter connects and the tab keys work
    AUTO_FOCUS = "#connect-button"
    BINDINGS = [
        Binding(a.key, a.action, a.title, show=a.show, priority=a.action == "abort")
        for a in ACTIONS
        if a.key and a.action not in ("command_palette", "quit")
    ]

    status: var[LinkStatus] = var(LinkStatus)
    """The open link's status, from the latest ``LiveUpdate`` (the panes watch it)."""

    def __init__(
        self,
        uri: str | None = None,
        history_path: Path | None = None,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        data_root: Path | None = None,
        autoconnect: bool = False,
        simulator: SimulatorAccess | None = None,
        driver_class: type | None = None,
    ) -> None:
        super().__init__(driver_class=driver_class)
        self.simulator = simulator  # what the registered simulator offers (sim:// decks, ground truth)
        self.history_path = history_path or uri_history.default_path()
        self.initial_uri = uri
        self.timeout_s = timeout_s
        self.data_root = data_root or Path.cwd()
        self.autoconnect = autoconnect
        self.link: Link | None = None
        self.telemetry: DashboardTelemetry | None = None
        self._session: CancelToken | None = None  # the connection under way or up (see _link_worker)
        self._session_uri = ""
        self.flight_active = threading.Event()
        self._log_handler = _ToLogPane(self)
        self.quitting = False
        self._auto_focus_pending = True
        self.bugs: list[str] = []  # workers that failed with an exception other than UserFacingError

    # ----------------------------------------------------------------- layout
    def compose(self) -> ComposeResult:
        yield Header()
        panes = {
            "connect": ConnectPane,
            "dashboard": DashboardPane,
            "datasets": DatasetsPane,
            "training": TrainingPane,
            "deck": DeckPane,
            "flight": FlightPane,
            "parameters": ParametersPane,
            "console": ConsolePane,
            "log": LogPane,
        }
        with TabbedContent(initial="connect", id="tabs"):
            for tab, title in TABS:
                with TabPane(title, id=tab):
                    yield panes[tab](id=f"{tab}-pane")
        yield Footer()

    def on_mount(self) -> None:
        logging.getLogger("groundstation").addHandler(self._log_handler)
        logging.getLogger("cflib").addHandler(self._log_handler)
        if self.autoconnect and self.initial_uri:
            self.action_connect()

    def on_unmount(self) -> None:
        logging.getLogger("groundstation").removeHandler(self._log_handler)
        logging.getLogger("cflib").removeHandler(self._log_handler)
        if self._session is not None:
            self._session.cancel("the app closed")  # the link's worker closes it

    # ----------------------------------------------------------------- reporting
    def report(self, text: str, severity: str = "information", detail: str = "") -> None:
        """A line in the Log tab (``detail`` under it); warnings and errors also notify. Safe from the UI
        thread only."""
        self.query_one(LogPane).add(text, severity, detail)
        if severity in ("warning", "error"):
            self.notify(text, severity=severity, timeout=6 if severity == "warning" else 10)

    def on_report(self, message: Report) -> None:
        self.report(message.text, message.severity, message.detail)

    @on(Worker.StateChanged)
    def _report_failed_worker(self, event: Worker.StateChanged) -> None:
        if event.state is WorkerState.ERROR and event.worker.exit_on_error is False:
            report, bug = failure_report(event.worker)
            if bug:
                self.bugs.append(report.text)
            self.report(report.text, report.severity, report.detail)

    # ----------------------------------------------------------------- link
    def action_scan(self) -> None:
        self.query_one(ConnectPane).scan()

    def action_connect(self, uri: str | None = None) -> None:
        uri = (uri or self.query_one(ConnectPane).uri).strip()
        if not uri:
            self.report("connect: type a URI first (radio://0/80/2M, usb://0, udp://..., sim://0)", "error")
            return
        if self.link is not None:
            self.report(f"already connected to {self.link.uri}; disconnect first (F7)", "warning")
            return
        if self._session is not None:
            self.report(f"already connecting to {self._session_uri}; F7 gives up", "warning")
            return
        self._session, self._session_uri = CancelToken(), uri
        self.query_one(ConnectPane).connecting(uri, self.timeout_s)
        self._link_worker(uri, self._session)

    @work(thread=True, name="connect", group="link", exit_on_error=False)
    def _link_worker(self, uri: str, session: CancelToken) -> None:
        """The link's whole life on this thread: connect, hand it over (``LinkUp``), pump the dashboard
        telemetry until the link is lost or ``session`` is cancelled, then close it."""
        try:
            link = connect(uri, self.timeout_s)
        except UserFacingError as exc:
            self.post_message(LinkDown(uri, str(exc), session))
            return
        except Exception as exc:  # noqa: BLE001 - cflib and the sim driver raise plain exceptions for a malformed URI
            logger.debug("connecting to %s failed", uri, exc_info=True)
            self.post_message(LinkDown(uri, f"{type(exc).__name__}: {exc}", session))
            return
        try:
            telemetry = DashboardTelemetry(link)
            telemetry.start()
        except BaseException:
            _close(link)
            self.post_message(LinkDown(uri, "the dashboard telemetry could not start", session))
            raise
        try:
            follow_console(link, lambda text: self.post_message(ConsoleText(text)))
            self.post_message(LinkUp(link, telemetry, session))
            self._pump(telemetry, session)
        finally:
            telemetry.stop()
            _close(link)

    def _pump(self, telemetry: DashboardTelemetry, session: CancelToken) -> None:
        """The link worker's loop: pump, post, until the link goes or its session is cancelled."""
        while not session.cancelled:
            telemetry.follow_link_bus = not self.flight_active.is_set()
            status, new_samples, _events = telemetry.pump()
            self.post_message(LiveUpdate(status, new_samples, session))
            if status.state in LOST_STATES:
                self.post_message(LinkDown(status.uri, status.message or f"link {status.state}", session))
                return
            session.wait(PUMP_PERIOD_S)

    def on_link_up(self, message: LinkUp) -> None:
        if message.session is not self._session or message.session.cancelled:
            return  # given up before it arrived; its worker closes it
        self.link, self.telemetry = message.link, message.telemetry
        uri = message.link.uri
        history, note = uri_history.load_history(self.history_path)
        note = note or uri_history.save_history(self.history_path, uri_history.remember(history, uri))
        if note:
            self.report(note, "warning")
        self.query_one(ConnectPane).connected(uri)
        self.query_one(ParametersPane).load(self.link)
        missing = [note.split(" is not in ")[0] for note in self.telemetry.status.notes]
        if missing:
            self.report(f"dashboard: not in this firmware's log TOC, so not shown: {', '.join(missing)}")
        self.report(f"connected to {uri}")
        self.sub_title = uri
        self.query_one(DeckPane).link_up(uri)
        self.action_show_tab("dashboard")

    def on_link_down(self, message: LinkDown) -> None:
        if message.session is not self._session:
            return  # a connection given up before; its last words no longer matter
        self._forget_link()
        self.query_one(ConnectPane).disconnected(message.reason)
        self.sub_title = ""
        self.report(f"{message.uri}: {message.reason}", "error")

    def on_live_update(self, message: LiveUpdate) -> None:
        if message.session is self._session and self.link is not None:
            self.status = message.status

    def on_console_text(self, message: ConsoleText) -> None:
        self.query_one(ConsolePane).write(message.text)

    def on_task_progress(self, message: TaskProgress) -> None:
        for pane_type in (DatasetsPane, TrainingPane, DeckPane, FlightPane):  # TASKS: the tasks each shows
            pane = self.query_one(pane_type)
            if message.event.task in pane.TASKS:
                pane.progress(message.event)

    def on_weights_exported(self, message: WeightsExported) -> None:
        self.query_one(DeckPane).offer_weights(message.path)

    def action_disconnect(self) -> None:
        if self._session is None:
            self.report("not connected")
            return
        was_up, uri = self.link is not None, self._session_uri
        self._forget_link()
        self.query_one(ConnectPane).disconnected("")
        self.sub_title = ""
        self.report(f"disconnected from {uri}" if was_up else f"gave up connecting to {uri}")

    def _forget_link(self) -> None:
        """Let the link go: its worker closes it (cflib joins its driver threads on close, about 2 s on a
        silent UDP peer, which the UI must not wait for)."""
        if self._session is not None:
            self._session.cancel("disconnected")
        self._session, self.link, self.telemetry = None, None, None
        self.status = LinkStatus()

    def require_link(self, what: str) -> Link | None:
        if self.link is None:
            self.report(f"{what}: connect to a Crazyflie (or sim://0) first", "error")
        return self.link

    # ----------------------------------------------------------------- quitting
    def _busy_tasks(self) -> list:
        """The panes whose worker must end before the app may exit (see the module docstring)."""
        panes = (self.query_one(FlightPane), self.query_one(DatasetsPane), self.query_one(TrainingPane))
        return [pane for pane in panes if pane.busy]

    async def action_quit(self) -> None:
        flight = self.query_one(FlightPane)
        if self.quitting:
            if flight.busy:
                flight.abort()  # a further abort stops the motors
                self.report("quit: motors stopped", "warning")
            return
        busy = self._busy_tasks()
        if not busy:
            self.exit()
            return
        self.quitting = True
        if self.query_one(DatasetsPane) in busy:
            self.query_one(DatasetsPane).stop_recording()
            self.report("quit: stopping the recording and closing its dataset")
        if self.query_one(TrainingPane) in busy:
            self.query_one(TrainingPane).cancel()
        if flight.busy:
            flight.land_now()
            self.sub_title = "landing… then quitting (ctrl+q again: motors off)"
            self.notify("landing… the app quits once the Crazyflie is down", severity="warning")
        self._quit_when_safe()

    @work(name="quit", group="quit", exclusive=True)
    async def _quit_when_safe(self) -> None:
        flight = self.query_one(FlightPane)

        async def settled(timeout_s: float) -> bool:
            deadline = time.monotonic() + timeout_s
            while self._busy_tasks() and time.monotonic() < deadline:
                flight.land_now()  # also a run that had not begun when quit was pressed
                await asyncio.sleep(0.05)
            return not self._busy_tasks()

        if not await settled(QUIT_LAND_S):
            if flight.busy:
                flight.abort()  # still not down: stop the motors
                logger.warning("quit: the flight did not end within %.0f s; motors stopped", QUIT_LAND_S)
            await settled(QUIT_STOP_S)
        self.exit()

    async def session_ended(self) -> None:
        """The operator's session went away (the browser tab closed or reloaded, SIGTERM, SIGHUP; see
        web_driver.py): leave as the first ctrl+q does, landing a flight first. A repeat changes nothing,
        where a second ctrl+q would stop the motors at once: only the operator asks for that."""
        if not self.quitting:
            await self.action_quit()

    # ----------------------------------------------------------------- focus
    def on_descendant_focus(self) -> None:
        self._auto_focus_pending = False

    def watch_app_focus(self, focused: bool) -> None:
        # Textual's web driver starts the app unfocused, so AUTO_FOCUS never applied and Enter did nothing
        # in a browser: apply it when the app first has focus, unless a widget has had focus already.
        if focused and self._auto_focus_pending and self.screen.focused is None:
            self._auto_focus_pending = False
            with contextlib.suppress(NoMatches):
                self.screen.set_focus(self.query_one(self.AUTO_FOCUS))

    # ----------------------------------------------------------------- other actions
    def action_show_tab(self, tab: str) -> None:
        # a focused widget in the tab left behind would pull the tabs back to it
        self.set_focus(None)
        self.query_one(TabbedContent).active = tab

    def action_show_help(self) -> None:
        self.push_screen(HelpScreen())

    def action_axis(self, axis: str) -> None:
        self.query_one(DashboardPane).select_axis(axis)

    def action_abort(self) -> None:
        self.query_one(FlightPane).abort()

    def action_fly(self) -> None:
        self.query_one(FlightPane).start()

    def action_record_toggle(self) -> None:
        self.query_one(DatasetsPane).toggle_recording()

    def action_import_usd(self) -> None:
        self.query_one(DatasetsPane).import_usd()

    def action_train_start(self) -> None:
        self.query_one(TrainingPane).start()

    def action_train_cancel(self) -> None:
        self.query_one(TrainingPane).cancel()

    def action_deck_status(self) -> None:
        self.query_one(DeckPane).refresh_status()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        # the abort keys (space, and escape even in a text field) are taken only while a flight runs
        if action == "abort":
            return self.flight_active.is_set()
        return True

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        yield from super().get_system_commands(screen)
        for entry in ACTIONS:
            if entry.action in ("command_palette", "quit"):
                continue
            key = f" [{entry.key}]" if entry.key else ""
            yield SystemCommand(
                entry.title + key, entry.help, lambda a=entry.action: self.call_later(self.run_action, a)
            )


def _close(link: Link) -> None:
    try:
        link.close()
    except Exception as exc:  # noqa: BLE001 - a link that is already gone is closed enough
        logger.debug("closing %s: %s", link.uri, exc)
