"""Training tab: datasets and a config (preset or YAML file), start and cancel, a progress bar with ETA,
a live loss curve (train and validation per epoch, and the step loss), the evaluation table when done,
and export of the trained model (blob or C header)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.message import Message
from textual.widgets import Button, Input, Label, ProgressBar, Select, Static

from groundstation.app_services.training_runs import (
    EXPORT_FORMATS,
    TrainingOutcome,
    export_model,
    train_and_save,
)
from groundstation.tui.messages import TaskProgress, WeightsExported
from groundstation.tui.pane import Pane
from groundstation.tui.plots import LinePlot
from neurocf_common.cancel import CancelToken
from neurocf_common.progress import ProgressEvent, format_duration
from training.config import PRESETS


class TrainingPane(Pane):
    TASKS = ("train",)

    class Trained(Message, bubble=False):
        def __init__(self, outcome: TrainingOutcome) -> None:
            super().__init__()
            self.outcome = outcome

    class Exported(Message, bubble=False):
        def __init__(self, summary: str, out: Path, fmt: str) -> None:
            super().__init__()
            self.summary = summary
            self.out = out
            self.fmt = fmt

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.cancel_token = CancelToken()
        self.running = False
        self.step_losses: list[tuple[int, float]] = []
        self.epoch_losses: list[tuple[int, float | None, float]] = []
        self.outcome = None
        self.worker = None  # the training's worker: quitting cancels it and waits for the model to be saved

    def compose(self) -> ComposeResult:
        root = self.app.data_root
        yield Label("Datasets (dataset folders, µSD logs or folders of them; separated by spaces)")
        yield Input(str(root / "datasets"), id="train-data")
        with Horizontal(classes="row"):
            yield Select(
                [(p, p) for p in sorted(PRESETS)], value="default", id="train-preset", allow_blank=False
            )
            yield Input(placeholder="config YAML (optional)", id="train-config")
            yield Input(placeholder="epochs (config's)", id="train-epochs")
            yield Input(str(root / "models" / "model"), id="train-out")
        with Horizontal(classes="row"):
            yield Button("Start training", id="train-start", variant="primary")
            yield Button("Cancel", id="train-cancel", variant="warning")
            yield Select(
                [(f, f) for f in EXPORT_FORMATS], value="blob", id="export-format", allow_blank=False
            )
            yield Input(str(root / "models" / "model.snnw"), id="export-out")
            yield Button("Export", id="train-export")
        yield ProgressBar(total=1.0, id="train-progress", show_eta=False)
        yield Static("idle", id="train-status", markup=False)
        with Horizontal(id="train-body"):
            yield LinePlot("loss", id="plot-loss")
            yield Static("", id="train-eval", markup=False)

    @on(Button.Pressed, "#train-start")
    def start(self) -> None:
        if self.running:
            self.report("training is already running", "warning")
            return
        paths = self.query_one("#train-data", Input).value.split()
        preset = str(self.query_one("#train-preset", Select).value)
        config_file = self.query_one("#train-config", Input).value.strip() or None
        epochs_text = self.query_one("#train-epochs", Input).value.strip()
        try:
            epochs = int(epochs_text) if epochs_text else None
        except ValueError:
            self.report(f"training: epochs {epochs_text!r} is not a whole number", "error")
            return
        out = Path(self.query_one("#train-out", Input).value.strip()).expanduser()
        self.cancel_token = CancelToken()
        self.running = True
        self.step_losses, self.epoch_losses = [], []
        self._status(f"loading {len(paths)} path(s) ...")

        self.worker = self._train(paths, out, preset, config_file, epochs)

    @work(thread=True, name="train", group="train", exit_on_error=False)
    def _train(
        self, paths: list[str], out: Path, preset: str, config_file: str | None, epochs: int | None
    ) -> None:
        try:
            outcome = train_and_save(
                paths,
                out,
                preset,
                config_file,
                epochs,
                lambda e: self.post_message(TaskProgress(e)),
                self.cancel_token,
            )
        finally:
            self.running = False
        self.post_message(self.Trained(outcome))

    @property
    def busy(self) -> bool:
        return self.worker is not None and not self.worker.is_finished

    @on(Button.Pressed, "#train-cancel")
    def cancel(self) -> None:
        if not self.running:
            self.report("no training is running")
            return
        self.cancel_token.cancel("cancelled")
        self.report("cancelling training at the next step; the best model so far is kept")

    def progress(self, event: ProgressEvent) -> None:
        data = event.data
        bar = self.query_one("#train-progress", ProgressBar)
        if event.fraction is not None:
            bar.update(total=1.0, progress=event.fraction)
        if event.kind == "progress":
            if "val_loss" in data:
                self.epoch_losses.append((data["step"], data.get("train_loss"), data["val_loss"]))
            elif "loss" in data:
                self.step_losses.append((data["step"], data["loss"]))
            eta = format_duration(data.get("eta_s"))
            self._status(f"{event.message}  [{100 * (event.fraction or 0):3.0f} %, ETA {eta}]")
            self.redraw()
        else:
            self._status(f"{event.kind}: {event.message}")

    def redraw(self) -> None:
        series = {}
        if self.step_losses:
            steps, losses = zip(*self.step_losses, strict=True)
            series["step loss"] = (np.array(steps), np.array(losses))
        if self.epoch_losses:
            steps, train, val = zip(*self.epoch_losses, strict=True)
            series["train (epoch)"] = (np.array(steps), np.array([np.nan if v is None else v for v in train]))
            series["validation"] = (np.array(steps), np.array(val))
        self.query_one("#plot-loss", LinePlot).show_xy(series)

    @on(Trained)
    def finished(self, message: Trained) -> None:
        self.outcome = outcome = message.outcome
        self._status(outcome.summary)
        self.query_one("#train-eval", Static).update(outcome.evaluation)
        self.report(outcome.summary.splitlines()[0])

    @on(Button.Pressed, "#train-export")
    def export(self) -> None:
        spec = (
            str(self.outcome.model_dir) if self.outcome else self.query_one("#train-out", Input).value.strip()
        )
        fmt = str(self.query_one("#export-format", Select).value)
        out = Path(self.query_one("#export-out", Input).value.strip()).expanduser()
        self._export(spec, out, fmt)

    @work(thread=True, name="export", group="export", exit_on_error=False)
    def _export(self, spec: str, out: Path, fmt: str) -> None:
        self.post_message(self.Exported(export_model(spec, out, fmt), out, fmt))

    @on(Exported)
    def _exported(self, message: Exported) -> None:
        self.report(message.summary)
        if message.fmt == "blob":  # ready to upload: the Deck tab's weights field offers it
            self.post_message(WeightsExported(message.out))

    def _status(self, text: str) -> None:
        self.query_one("#train-status", Static).update(text)
