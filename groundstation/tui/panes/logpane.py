"""Log tab: what the app did and every warning and error, with the time."""

from __future__ import annotations

import time

from textual.app import ComposeResult
from textual.widgets import Log

from groundstation.tui.pane import Pane

MARKS = {"information": " ", "warning": "!", "error": "E"}


class LogPane(Pane):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.entries: list[tuple[str, str]] = []

    def compose(self) -> ComposeResult:
        yield Log(id="app-log", max_lines=5000)

    def add(self, text: str, severity: str = "information", detail: str = "") -> None:
        """One entry; ``detail`` (lines, such as a bug's traceback) is shown indented under it."""
        self.entries.append((severity, text))
        stamp = time.strftime("%H:%M:%S")
        log = self.query_one(Log)
        log.write_line(f"{stamp} {MARKS.get(severity, ' ')} {text}")
        if detail:
            log.write_lines(f"           {line}" for line in detail.splitlines())
