"""The driver of the TUI process that serves one browser tab (``groundstation tui --web``, see
``groundstation/webtui.py``): Textual's ``WebDriver``, except that the session going away lands a flight.

Textual's driver turns textual-serve's "quit" packet (sent when the tab's WebSocket closes), SIGINT and
SIGTERM into an immediate exit, which would leave a Crazyflie in the air. Here those, SIGHUP, and the end
of standard input (the server gone) all call the app's ``session_ended()``: the path of the first
ctrl+q, which lands a flight, closes a recording and keeps the best model before the app exits. Output
written after the server has gone is dropped instead of raising, so the app lives on to land.
"""

from __future__ import annotations

import asyncio
import os
import signal

from textual import messages
from textual.drivers.web_driver import WebDriver


class SessionWebDriver(WebDriver):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._output_gone = False
        self._write = self._write_unless_gone

    def _write_unless_gone(self, data: bytes) -> None:
        if self._output_gone:
            return
        try:
            os.write(self.fileno, data)
        except (BrokenPipeError, OSError):
            self._output_gone = True

    def start_application_mode(self) -> None:
        super().start_application_mode()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, self.session_gone)  # in place of the parent's immediate exit

    def on_meta(self, packet_type: str, payload: dict[str, object]) -> None:
        if packet_type == "quit":
            self.session_gone()
        else:
            super().on_meta(packet_type, payload)

    def run_input_thread(self) -> None:
        super().run_input_thread()
        if not self.exit_event.is_set():  # the input ended but the app did not stop it: the server is gone
            self.session_gone()

    def session_gone(self) -> None:
        """Safe from any thread: ask the app to land and quit (repeats are harmless)."""
        app = self._app
        ended = getattr(app, "session_ended", None)
        if ended is None:
            app.post_message(messages.ExitApp())
        else:
            app.call_later(ended)
