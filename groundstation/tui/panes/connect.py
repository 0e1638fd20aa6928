"""Connect tab: scan every driver (radio, USB, UDP simulators and ``sim://``), a URI field that suggests
from the history, and the connection's progress. With no radio found, the field offers the simulator."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.suggester import SuggestFromList
from textual.widgets import Button, Input, Label, LoadingIndicator, OptionList, Static

from groundstation.app_services import uri_history
from groundstation.crazyflie.link import scan


class ConnectPane(Vertical):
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
            self.app.report(self._history_note, "warning")

    def _choices(self, found: list[str]) -> list[str]:
        seen: list[str] = []
        for uri in found + self._history + [uri_history.SIMULATOR_URI]:
            if uri not in seen:
                seen.append(uri)
        return seen

    @property
    def uri(self) -> str:
        return self.query_one("#uri", Input).value

    async def on_button_pressed(self, event: Button.Pressed) -> None:
        actions = {"connect-button": "connect", "scan-button": "scan", "disconnect-button": "disconnect"}
        if event.button.id in actions:
            event.stop()
            await self.app.run_action(actions[event.button.id])

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "uri":
            self.app.action_connect()

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.query_one("#uri", Input).value = str(event.option.prompt)

    def scan(self) -> None:
        self._status("scanning the radio, USB, UDP and simulator drivers ...")

        def work() -> None:
            result = scan()  # a simulator registered at startup is listed with the hardware
            self.app.call_from_thread(self._scanned, result.uris, result.notes)

        self.app.run_task("scan", work, exclusive=True)

    def _scanned(self, uris: list[str], notes: list[str]) -> None:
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
            self.app.report(f"scan: {note}")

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
