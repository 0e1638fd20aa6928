"""The ground station's Textual app: tabs over the core, the link, and the long tasks in workers.

Threads: cflib calls back on its own threads and the core hands those callbacks over through the link's
``EventBus``; here a telemetry worker thread pumps the dashboard's ``DashboardTelemetry`` every
``PUMP_PERIOD_S`` and posts a ``LiveUpdate`` message, console text arrives as ``ConsoleText`` messages
posted from cflib's thread, and connecting, scanning, recording, training, flashing and flying each run in
a thread worker (``run_task``) that reports through messages. The UI thread only reads snapshots.

Quitting (ctrl+q) never leaves a Crazyflie in the air or a dataset open: a running flight is aborted
(it lands from where it is), a recording is stopped (what arrived is written and the dataset closed) and
a training cancelled (the best model so far is saved); the app shows "landing…" during a flight and exits
once those workers have finished, after at most ``QUIT_LAND_S`` (then a second abort stops the motors,
and the app waits ``QUIT_STOP_S`` more). A second ctrl+q meanwhile stops the motors at once.

Errors: every worker body runs inside ``run_task``, which turns a ``UserFacingError`` into its message and
any other exception into one line (the traceback goes to the ``logging`` log, never to the screen); both
appear as a notification and in the Log tab.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding
from textual.css.query import NoMatches
from textual.screen import Screen
from textual.widgets import Footer, Header, TabbedContent, TabPane

from groundstation.app_services import uri_history
from groundstation.app_services.live import DashboardTelemetry, LinkStatus
from groundstation.crazyflie.link import DEFAULT_TIMEOUT_S, Link, connect
from groundstation.crazyflie.simulator_access import SimulatorAccess
from groundstation.tui.actions import ACTIONS, TABS
from groundstation.tui.help_screen import HelpScreen
from groundstation.tui.messages import ConsoleText, LinkDown, LinkUp, LiveUpdate, Report, TaskProgress
from groundstation.tui.panes.connect import ConnectPane
from groundstation.tui.panes.console import ConsolePane
from groundstation.tui.panes.dashboard import DashboardPane
from groundstation.tui.panes.datasets import DatasetsPane
from groundstation.tui.panes.deck import DeckPane
from groundstation.tui.panes.flight import FlightPane
from groundstation.tui.panes.logpane import LogPane
from groundstation.tui.panes.parameters import ParametersPane
from groundstation.tui.panes.training import TrainingPane
from neurocf_common.errors import UserFacingError

logger = logging.getLogger(__name__)

PUMP_PERIOD_S = 0.05
QUIT_LAND_S = 20.0  # the longest a quit waits for a flight to land (and a recording to close)
QUIT_STOP_S = 5.0  # after the motors were stopped
LOST_STATES = ("lost", "disconnected", "failed")


def while_mounted(handler):
    """A message handler that does nothing once the app's widgets are gone (messages still arrive from
    worker threads while the app shuts down)."""

    @functools.wraps(handler)
    def guarded(self, message):
        with contextlib.suppress(NoMatches):
            return handler(self, message)

    return guarded


class _ToLogPane(logging.Handler):
    """Warnings of the core and of cflib, as Report messages (posted from whatever thread logged)."""

    def __init__(self, app: App) -> None:
        super().__init__(logging.WARNING)
        self._app = app

    def emit(self, record: logging.LogRecord) -> None:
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
        self.status = LinkStatus()
        self.flight_active = threading.Event()
        self._pump_stop = threading.Event()
        self._log_handler = _ToLogPane(self)
        self.quitting = False
        self._auto_focus_pending = True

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
        self._close_link()

    # ----------------------------------------------------------------- reporting
    def report(self, text: str, severity: str = "information") -> None:
        """A line in the Log tab; warnings and errors also notify. Safe from the UI thread only."""
        self.query_one(LogPane).add(text, severity)
        if severity in ("warning", "error"):
            self.notify(text, severity=severity, timeout=6 if severity == "warning" else 10)

    @while_mounted
    def on_report(self, message: Report) -> None:
        self.report(message.text, message.severity)

    def run_task(self, name: str, body: Callable[[], object], group: str | None = None, exclusive=False):
        """Run ``body`` in a thread worker; its failure becomes a Report, never a traceback on screen."""

        def guarded() -> object:
            try:
                return body()
            except UserFacingError as exc:
                self.post_message(Report(f"{name}: {exc}", "error"))
            except Exception as exc:  # noqa: BLE001 - shown as one line; the traceback goes to the log
                logger.debug("%s failed", name, exc_info=True)
                self.post_message(Report(f"{name} failed: {type(exc).__name__}: {exc}", "error"))
            return None

        return self.run_worker(guarded, name=name, group=group or name, thread=True, exclusive=exclusive)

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
        self.query_one(ConnectPane).connecting(uri, self.timeout_s)
        self.run_task("connect", lambda: self._connect_worker(uri), group="link", exclusive=True)

    def _connect_worker(self, uri: str) -> None:
        try:
            link = connect(uri, self.timeout_s)
        except UserFacingError as exc:
            self.post_message(LinkDown(uri, str(exc)))
            return
        except Exception as exc:  # noqa: BLE001 - e.g. a malformed URI; one line, the traceback to the log
            logger.debug("connecting to %s failed", uri, exc_info=True)
            self.post_message(LinkDown(uri, f"{type(exc).__name__}: {exc}"))
            return
        try:
            telemetry = DashboardTelemetry(link)
            telemetry.start()
        except Exception:
            link.close()
            self.post_message(LinkDown(uri, "the dashboard telemetry could not start"))
            raise
        link.cf.console.receivedChar.add_callback(lambda text: self.post_message(ConsoleText(text)))
        stop = threading.Event()  # this link's own, so a late pump of an older link can never revive
        self.link, self.telemetry, self._pump_stop = link, telemetry, stop
        self.post_message(LinkUp(uri))
        self._pump(link, telemetry, stop)

    def _pump(self, link: Link, telemetry: DashboardTelemetry, stop: threading.Event) -> None:
        """The telemetry worker's loop: pump, post, until the link goes or the app asks it to stop."""
        while not stop.is_set():
            telemetry.follow_link_bus = not self.flight_active.is_set()
            status, new_samples, _events = telemetry.pump()
            self.post_message(LiveUpdate(status, new_samples))
            if status.state in LOST_STATES:
                self.post_message(LinkDown(status.uri, status.message or f"link {status.state}", link))
                return
            time.sleep(PUMP_PERIOD_S)

    @while_mounted
    def on_link_up(self, message: LinkUp) -> None:
        history, note = uri_history.load_history(self.history_path)
        note = note or uri_history.save_history(self.history_path, uri_history.remember(history, message.uri))
        if note:
            self.report(note, "warning")
        self.query_one(ConnectPane).connected(message.uri)
        self.query_one(ParametersPane).load(self.link)
        missing = [
            note.split(" is not in ")[0] for note in (self.telemetry.status.notes if self.telemetry else ())
        ]
        if missing:
            self.report(f"dashboard: not in this firmware's log TOC, so not shown: {', '.join(missing)}")
        self.report(f"connected to {message.uri}")
        self.sub_title = message.uri
        self.query_one(DeckPane).link_up(message.uri)
        self.action_show_tab("dashboard")

    @while_mounted
    def on_link_down(self, message: LinkDown) -> None:
        if message.link is not None and message.link is not self.link:
            return  # a link closed before; its last words no longer matter
        self._close_link(in_background=True)
        self.query_one(ConnectPane).disconnected(message.reason)
        self.sub_title = ""
        self.report(f"{message.uri}: {message.reason}", "error")

    @while_mounted
    def on_live_update(self, message: LiveUpdate) -> None:
        self.status = message.status
        self.query_one(DashboardPane).show_status(message.status)

    @while_mounted
    def on_console_text(self, message: ConsoleText) -> None:
        self.query_one(ConsolePane).write(message.text)

    @while_mounted
    def on_task_progress(self, message: TaskProgress) -> None:
        for pane_type in (DatasetsPane, TrainingPane, DeckPane, FlightPane):  # TASKS: the tasks each shows
            pane = self.query_one(pane_type)
            if message.event.task in pane.TASKS:
                pane.progress(message.event)

    def action_disconnect(self) -> None:
        if self.link is None:
            self.report("not connected")
            return
        uri = self.link.uri
        self._close_link(in_background=True)
        self.query_one(ConnectPane).disconnected("")
        self.sub_title = ""
        self.report(f"disconnected from {uri}")

    def _close_link(self, in_background: bool = False) -> None:
        """Forget the link now; close it here, or on a thread when the UI must not wait (cflib joins its
        driver threads on close, about 2 s on a silent UDP peer)."""
        self._pump_stop.set()
        telemetry, link = self.telemetry, self.link
        self.telemetry, self.link = None, None
        self.status = LinkStatus()

        def close() -> None:
            if telemetry is not None:
                telemetry.stop()
            if link is not None:
                try:
                    link.close()
                except Exception as exc:  # noqa: BLE001 - a link that is already gone is closed enough
                    logger.debug("closing %s: %s", link.uri, exc)

        if in_background:
            threading.Thread(target=close, name="close-link", daemon=True).start()
        else:
            close()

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
        self.run_worker(self._quit_when_safe(), name="quit", group="quit", exclusive=True)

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
