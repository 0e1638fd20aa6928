"""Datasets tab: record from the live link (training-grade 500 Hz stream, or monitoring log blocks) with
live counters of samples and drops, import µSD logs, and browse datasets with their manifests."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.message import Message
from textual.widgets import Button, DataTable, Input, Label, Select, Static

from groundstation.app_services.datasets import describe, find_datasets
from groundstation.record.recorder import PRESETS, Recorder, record_until
from groundstation.tui.messages import TaskProgress
from groundstation.tui.pane import Pane
from neurocf_common.progress import ProgressEvent
from training.data.importer import import_usdlog

COUNTERS_EVERY_S = 0.25


class DatasetsPane(Pane):
    TASKS = ("record", "import")

    class Counters(Message, bubble=False):
        """The recording's counters, as a line (four times a second)."""

        def __init__(self, text: str) -> None:
            super().__init__()
            self.text = text

    class Recorded(Message, bubble=False):
        def __init__(self, path: Path | None) -> None:
            super().__init__()
            self.path = path

    class Imported(Message, bubble=False):
        """The import worker is done with its logs."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._stop_recording = threading.Event()
        self.recording = False
        self.worker = None  # the recording's worker: quitting waits for it to close the dataset
        self.entries: dict[str, object] = {}

    def compose(self) -> ComposeResult:
        root = self.app.data_root / "datasets"
        yield Label("Record from the link")
        with Horizontal(classes="row"):
            yield Select([(p, p) for p in PRESETS], value="monitoring", id="record-preset", allow_blank=False)
            yield Input(str(root / "recording"), id="record-out")
            yield Button("Start/stop recording [F8]", id="record-button", variant="primary")
        yield Static("not recording", id="record-counters", markup=False)
        yield Label("Import µSD logs (one path or several, separated by spaces)")
        with Horizontal(classes="row"):
            yield Input(placeholder="/media/sd/log00", id="import-logs")
            yield Input(str(root), id="import-out")
            yield Button("Import", id="import-button")
        yield Label("Browse")
        with Horizontal(classes="row"):
            yield Input(str(root), id="browse-root")
            yield Button("Refresh", id="browse-button")
        with Horizontal(id="dataset-browser"):
            yield DataTable(id="dataset-table", cursor_type="row")
            yield Static("", id="dataset-manifest", markup=False)

    def on_mount(self) -> None:
        self.query_one("#dataset-table", DataTable).add_columns(
            "dataset", "source", "samples", "rate", "state"
        )
        self.refresh_list()

    # ------------------------------------------------------------- recording
    @on(Button.Pressed, "#record-button")
    def toggle_recording(self) -> None:
        if self.recording:
            self.stop_recording()
            return
        link = self.app.require_link("record")
        if link is None:
            return
        preset = str(self.query_one("#record-preset", Select).value)
        base = Path(self.query_one("#record-out", Input).value).expanduser()
        out = base.with_name(f"{base.name}-{time.strftime('%Y%m%d-%H%M%S')}")
        self._stop_recording.clear()
        self.recording = True
        self._counters(f"starting the {preset} recording into {out} ...")

        self.worker = self._record(link, out, preset)

    @work(thread=True, name="record", group="record", exit_on_error=False)
    def _record(self, link, out: Path, preset: str) -> None:
        def show(status, elapsed_s: float) -> None:
            text = (
                f"recording {preset} into {out}: {elapsed_s:.0f} s, {status.samples} samples,"
                f" {status.lost_samples} lost in {status.gaps} gaps"
            )
            if status.bad_packets:
                text += f", {status.bad_packets} bad packets"
            self.post_message(self.Counters(text))

        recorder = Recorder(link, out, preset)
        try:
            recorder.start()
            self.post_message(_progress("started", f"recording {preset} into {out}"))
            reason = record_until(recorder, None, show, self._stop_recording, status_every_s=COUNTERS_EVERY_S)
        except BaseException:
            reason = "error"
            raise
        finally:
            try:
                path = recorder.stop(reason) if recorder.writer is not None else None
            finally:
                self.recording = False
        if reason == "link lost":
            self.report(f"recording: the link was lost; kept what arrived in {path}", "error")
        self.post_message(self.Recorded(path))

    def stop_recording(self) -> None:
        """Ask the recording to end: the worker writes what arrived and closes the dataset."""
        self._stop_recording.set()

    @property
    def busy(self) -> bool:
        """A recording worker has not finished (its dataset may still be open)."""
        return self.worker is not None and not self.worker.is_finished

    @on(Recorded)
    def _recorded(self, message: Recorded) -> None:
        self._counters(f"last recording: {message.path}")
        self.report(f"recording written to {message.path}")
        self.refresh_list()

    @on(Counters)
    def _show_counters(self, message: Counters) -> None:
        self._counters(message.text)

    def _counters(self, text: str) -> None:
        self.query_one("#record-counters", Static).update(text)

    # ------------------------------------------------------------- import
    @on(Button.Pressed, "#import-button")
    def import_usd(self) -> None:
        logs = [Path(p).expanduser() for p in self.query_one("#import-logs", Input).value.split()]
        if not logs:
            self.report("import: name at least one µSD log file", "error")
            return
        out = Path(self.query_one("#import-out", Input).value).expanduser()
        self._import(logs, out)

    @work(thread=True, name="import", group="import", exit_on_error=False)
    def _import(self, logs: list[Path], out: Path) -> None:
        try:
            for number, log in enumerate(logs, start=1):
                target = out / (f"{log.parent.name}-{log.name}" if log.parent.name else log.name)
                dataset = import_usdlog(log, target)
                self.post_message(
                    _progress(
                        "progress",
                        f"{log} -> {target} ({dataset.n_samples} samples, {dataset.rate_hz:.1f} Hz)",
                        number / len(logs),
                        "import",
                    )
                )
        finally:
            self.post_message(self.Imported())  # the logs imported before a failure are listed too

    # ------------------------------------------------------------- browsing
    @on(Imported)
    @on(Button.Pressed, "#browse-button")
    def refresh_list(self) -> None:
        root = Path(self.query_one("#browse-root", Input).value).expanduser()
        table = self.query_one("#dataset-table", DataTable)
        table.clear()
        self.entries = {}
        for path in find_datasets(root):
            entry = describe(path)
            self.entries[str(path)] = entry
            summary = entry.summary or {}
            state = "ok" if not entry.problem else "damaged" if entry.summary is None else "unclosed"
            table.add_row(
                str(path.relative_to(root)) if path != root else path.name,
                (summary.get("source") or {}).get("kind", "?"),
                str(summary.get("n_samples", "?")),
                f"{summary.get('rate_hz', 0):.0f} Hz" if summary else "?",
                state,
                key=str(path),
            )

    @on(DataTable.RowHighlighted, "#dataset-table")
    def _show_manifest(self, event: DataTable.RowHighlighted) -> None:
        if event.row_key is None:
            return
        entry = self.entries.get(str(event.row_key.value))
        if entry is None:
            return
        text = json.dumps(entry.summary, indent=1, default=str) if entry.summary else ""
        if entry.problem:
            text = f"problem: {entry.problem}\n{text}"
        self.query_one("#dataset-manifest", Static).update(text)

    def progress(self, event: ProgressEvent) -> None:
        if event.task == "import" or event.kind != "progress":
            self.report(f"{event.task}: {event.message}")


def _progress(kind: str, message: str, fraction: float | None = None, task: str = "record"):
    return TaskProgress(ProgressEvent(kind, task, fraction, message))
