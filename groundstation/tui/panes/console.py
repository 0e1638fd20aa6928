"""Console tab: the firmware's console text (CRTP console port) as it arrives."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.widgets import Label, Log

from groundstation.tui.pane import Pane


class ConsolePane(Pane):
    def compose(self) -> ComposeResult:
        yield Label("Firmware console (what the Crazyflie prints with DEBUG_PRINT)")
        yield Log(id="console-log", max_lines=5000)

    def write(self, text: str) -> None:
        self.query_one(Log).write(text)

    @property
    def text(self) -> str:
        return "\n".join(str(line) for line in self.query_one(Log).lines)
