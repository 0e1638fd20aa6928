"""Connect tab: scan every driver (radio, USB, UDP simulators and ``sim://``), a URI field that suggests
from the history, and the connection's progress. With no radio found, the field offers the simulator."""

from __future__ import annotations

from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.message import Message
from textual.suggester import SuggestFromList
from textual.widgets import Button, Input, Label, LoadingIndicator, OptionList, Static

from groundstation.app_services import uri_history
from groundstation.crazyflie.link import scan
from groundstation.tui.pane import Pane


class ConnectPane(Pane):
    class Scanned(Message, bubble=False):
        def __init__(self, uris: list[str], notes: list[str]) -> None:
            super().__init__()
            self.uris = uris
            self.notes = notes

    def compose(self) -> ComposeResult:
        history, self._history_note = uri_history.load_history(self.app.history_path)
        self._history = history
        start = self.app.initial_uri or uri_history.default_uri([], history)
        yield Label("Crazyflie URI (radio://0/80/2M, usb://0, udp://127.0.0.1:19850, sim://0)")
        with Horizontal(id="connect-row"):
            yield Input(
                start,
                id="uri",
                suggester=SuggestFromList(history + [uri_history.SIMULATOR_URI], case_sensitive=False),
            )
            yield Button("Connect [F6]", id="connect-button", variant="primary")
            yield Button("Scan [F5]", id="scan-button")
            yield Button("Disconnect [F7]", id="disconnect-button")
        yield LoadingIndicator(id="connect-busy")
        yield Static("not connected", id="connect-status", markup=False)
        yield Label("Found (select to use) and recent URIs:")
        yield OptionList(*self._choices([]), id="found")

    def on_mount(self) -> None:
        self.query_one("#connect-busy").display = False
        if self._history_note:
            self.report(self._history_note, "warning")

    def _choices(self, found: list[str]) -> list[str]:
        seen: list[str] = []
        for uri in found + self._history + [uri_history.SIMULATOR_URI]:
            if uri not in seen:
                seen.append(uri)
        return seen

    @property
    def uri(self) -> str:
        return self.query_one("#uri", Input).value

    @on(Button.Pressed, "#connect-button")
    @on(Input.Submitted, "#uri")
    def _connect(self) -> None:
        self.app.action_connect()

    @on(Button.Pressed, "#scan-button")
    def _scan(self) -> None:
        self.app.action_scan()

    @on(Button.Pressed, "#disconnect-button")
    def _disconnect(self) -> None:
        self.app.action_disconnect()

    @on(OptionList.OptionSelected, "#found")
    def _use_found(self, event: OptionList.OptionSelected) -> None:
        self.query_one("#uri", Input).value = str(event.option.prompt)

    def scan(self) -> None:
        self._status("scanning the radio, USB, UDP and simulator drivers ...")
        self._scan_worker()

    @work(thread=True, name="scan", group="scan", exclusive=True, exit_on_error=False)
    def _scan_worker(self) -> None:
        result = scan()  # a simulator registered at startup is listed with the hardware
        self.post_message(self.Scanned(result.uris, result.notes))

    @on(Scanned)
    def _scanned(self, message: Scanned) -> None:
        uris, notes = message.uris, message.notes
        found = self.query_one("#found", OptionList)
        found.clear_options()
        found.add_options(self._choices(uris))
        hardware = [u for u in uris if not u.startswith("sim://")]
        if not self.app.link:
            self.query_one("#uri", Input).value = uri_history.default_uri(uris, self._history)
        summary = f"found {len(uris)}: {', '.join(uris)}" if uris else "no Crazyflie found"
        if not hardware:
            summary += "; no radio or USB Crazyflie, so the simulator (sim://0) is offered"
        self._status(summary)
        for note in notes:
            self.report(f"scan: {note}")

    def connecting(self, uri: str, timeout_s: float) -> None:
        self.query_one("#connect-busy").display = True
        self._status(f"connecting to {uri} (gives up after {timeout_s:g} s) ...")

    def connected(self, uri: str) -> None:
        self.query_one("#connect-busy").display = False
        self._history = uri_history.remember(self._history, uri)
        self._status(f"connected to {uri}")

    def disconnected(self, reason: str) -> None:
        self.query_one("#connect-busy").display = False
        self._status(f"not connected: {reason}" if reason else "not connected")

    def _status(self, text: str) -> None:
        self.query_one("#connect-status", Static).update(text)
