"""Deck tab: the SNN deck's port, firmware and protocol versions, active slot, blob CRC and statistics;
flash its firmware, upload weights (with progress and verification) and download its flight log. Each
overwrite asks first.

The port: connected to ``sim://N`` whose simulated Crazyflie carries a deck (``groundstation --sim-deck``),
the field is filled with ``sim://N``, which ``choose_deck_port`` resolves to that flying deck's USB pty, so
an upload reaches the controller in the loop. Without ``--sim-deck``, ``Start separate deck_sim`` runs a
``deck_sim`` of its own (not in any flight loop) and fills in its USB pty."""

from __future__ import annotations

from pathlib import Path

from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.message import Message
from textual.widgets import Button, Input, Label, ProgressBar, Static

from groundstation.app_services.deck import DeckStatus, open_deck, read_status
from groundstation.crazyflie.simulator_access import NO_SIMULATOR
from groundstation.deck import decklog
from groundstation.deck.flash import flash, validate_hex
from groundstation.deck.upload import upload_verified
from groundstation.deck.weights import deck_weights
from groundstation.tui.confirm import ConfirmScreen
from groundstation.tui.messages import TaskProgress
from groundstation.tui.pane import Pane
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressEvent


class DeckPane(Pane):
    TASKS = ("flash", "upload", "deck-log")

    class Where(Message, bubble=False):
        """Which deck the port field names: a line for under it, and the port when one was found."""

        def __init__(self, text: str, port: str = "") -> None:
            super().__init__()
            self.text = text
            self.port = port

    class StatusRead(Message, bubble=False):
        def __init__(self, status: DeckStatus) -> None:
            super().__init__()
            self.status = status

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.deck_sim = None
        self.last_status = None
        self.offered_weights = ""  # what offer_weights last filled in (replaced by the next offer)

    def compose(self) -> ComposeResult:
        with Horizontal(classes="row"):
            yield Input(
                placeholder="USB serial port, or sim://N (empty: the one Teensy plugged in)", id="deck-port"
            )
            yield Button("Status", id="deck-status-button", variant="primary")
            yield Button("Start separate deck_sim", id="deck-sim-button")
        yield Static("", id="deck-where", markup=False)
        yield Static("no deck read yet", id="deck-status", markup=False)
        yield Label("Weights to upload (model directory, .snnw or tinysnn:PATH; empty: models/default)")
        with Horizontal(classes="row"):
            yield Input(placeholder="models/my-model", id="deck-weights")
            yield Button("Upload and verify", id="deck-upload-button")
        yield Label("Deck firmware (.hex) to flash over USB (teensy_loader_cli)")
        with Horizontal(classes="row"):
            yield Input(placeholder="deck_firmware/build/m7/deck.hex", id="deck-hex")
            yield Button("Flash firmware", id="deck-flash-button")
        yield Label("Download the deck's flight log to")
        with Horizontal(classes="row"):
            yield Input(str(self.app.data_root / "deck-logs" / "deck.decklog"), id="deck-log-path")
            yield Button("Download log", id="deck-log-button")
        yield ProgressBar(total=1.0, id="deck-progress", show_eta=True)

    def on_unmount(self) -> None:
        if self.deck_sim is not None:
            self.deck_sim.stop()

    def _typed_port(self) -> str | None:
        """What the port field holds (read on the UI thread); workers resolve it with choose_deck_port:
        the typed port, or the one Teensy serial port present."""
        return self.query_one("#deck-port", Input).value.strip() or None

    def _transfer_running(self) -> bool:
        """Whether an upload, a flash or a log download is under way (then another one is refused, rather
        than started beside it on the same serial port)."""
        running = [w for w in self.workers if w.group == "deck transfer" and not w.is_finished]
        if running:
            self.report(f"deck: the {running[0].name} is still running; wait for it to finish", "warning")
        return bool(running)

    def link_up(self, uri: str) -> None:
        """Offer the deck on the simulated Crazyflie just connected to (``sim://N`` with ``--sim-deck``),
        unless the port field names another port."""
        typed = self._typed_port()
        if not uri.startswith("sim://") or (typed and not typed.startswith("sim://")):
            return
        self._find_flying_deck(uri)

    @work(thread=True, name="deck port", group="deck port", exclusive=True, exit_on_error=False)
    def _find_flying_deck(self, uri: str) -> None:
        try:
            if self.app.simulator is None:
                raise UserFacingError(NO_SIMULATOR)
            usb = self.app.simulator.deck_port(uri)
        except UserFacingError as exc:
            self.post_message(self.Where(f"{exc} (or use Start separate deck_sim)"))
            return
        where = f"port {uri}: the deck on the flying simulated Crazyflie {uri} (its USB serial {usb})"
        self.post_message(self.Where(where, uri))

    @on(Where)
    def _show_where(self, message: Where) -> None:
        self._where(message.text)
        if message.port:
            self.query_one("#deck-port", Input).value = message.port
            self.refresh_status()

    def _where(self, text: str) -> None:
        self.query_one("#deck-where", Static).update(text)

    def offer_weights(self, path: Path) -> None:
        """Fill in weights just exported, unless the field holds something the user typed."""
        field = self.query_one("#deck-weights", Input)
        if field.value.strip() in ("", self.offered_weights):
            field.value = self.offered_weights = str(path)

    @on(Button.Pressed, "#deck-sim-button")
    def start_sim(self) -> None:
        if self.deck_sim is not None:
            self.report(f"the simulated deck already runs on {self.deck_sim.usb}")
            return
        flash_file = self.app.data_root / "deck-sim" / "flash.bin"
        flash_file.parent.mkdir(parents=True, exist_ok=True)
        self._start_sim(flash_file)

    @work(thread=True, name="deck-sim", group="deck-sim", exclusive=True, exit_on_error=False)
    def _start_sim(self, flash_file: Path) -> None:
        if self.app.simulator is None:
            raise UserFacingError(NO_SIMULATOR)
        self.deck_sim = self.app.simulator.start_standalone_deck(flash_file)
        usb = self.deck_sim.usb
        self.report(f"simulated deck running; its USB serial is {usb}")
        self.post_message(self.Where(f"a separate deck_sim on {usb}: no Crazyflie flies with it", usb))

    @on(Button.Pressed, "#deck-status-button")
    def refresh_status(self) -> None:
        self._read_status(self._typed_port())

    @work(thread=True, name="deck status", group="deck status", exclusive=True, exit_on_error=False)
    def _read_status(self, typed: str | None) -> None:
        client, port = open_deck(typed, self.app.simulator)
        with client as deck:
            self.post_message(self.StatusRead(read_status(deck, port)))

    @on(StatusRead)
    def _show_status(self, message: StatusRead) -> None:
        self.last_status = message.status
        self.query_one("#deck-status", Static).update("\n".join(message.status.lines()))

    def _emit(self, kind: str, task: str, fraction: float | None, message: str) -> None:
        self.post_message(TaskProgress(ProgressEvent(kind, task, fraction, message)))

    @on(Button.Pressed, "#deck-upload-button")
    def upload(self) -> None:
        if self._transfer_running():
            return
        spec = self.query_one("#deck-weights", Input).value.strip() or None
        typed = self._typed_port()

        def confirmed(yes: bool | None) -> None:
            if yes:
                self._upload(spec, typed)
            else:
                self.report("upload cancelled")

        self.app.push_screen(
            ConfirmScreen(
                f"Upload {spec or 'the default model'} to the deck? It overwrites the deck's inactive slot,"
                " which then becomes the active weights."
            ),
            confirmed,
        )

    @work(thread=True, name="upload", group="deck transfer", exit_on_error=False)
    def _upload(self, spec: str | None, typed: str | None) -> None:
        weights = deck_weights(spec)  # a file that is no network is refused before anything is sent
        client, port = open_deck(typed, self.app.simulator)
        self._emit("started", "upload", 0.0, f"uploading {weights.name} ({len(weights.blob)} bytes)")
        with client as deck:
            report = upload_verified(
                deck, weights, lambda done, total: self._emit("progress", "upload", done / total, "")
            )
            status = read_status(deck, port)
        self._emit(
            "finished",
            "upload",
            1.0,
            f"{weights.name} active in slot {report.slot} (generation {report.generation},"
            f" CRC 0x{report.blob_crc:08X}), read back and verified",
        )
        self.post_message(self.StatusRead(status))

    @on(Button.Pressed, "#deck-flash-button")
    def flash_firmware(self) -> None:
        if self._transfer_running():
            return
        hex_path = Path(self.query_one("#deck-hex", Input).value.strip())
        try:
            image = validate_hex(hex_path)
        except Exception as exc:  # noqa: BLE001 - shown as the reason nothing was flashed
            self.report(f"flash: {exc}", "error")
            return

        def confirmed(yes: bool | None) -> None:
            if yes:
                self._flash(hex_path)
            else:
                self.report("flash cancelled")

        self.app.push_screen(
            ConfirmScreen(
                f"Flash {hex_path} ({image.data_bytes} bytes) onto the Teensy? It overwrites the deck's "
                "firmware."
            ),
            confirmed,
        )

    @work(thread=True, name="flash", group="deck transfer", exit_on_error=False)
    def _flash(self, hex_path: Path) -> None:
        flash(hex_path, progress=lambda e: self.post_message(TaskProgress(e)))
        self._emit("finished", "flash", 1.0, f"flashed {hex_path}")

    @on(Button.Pressed, "#deck-log-button")
    def download_log(self) -> None:
        if self._transfer_running():
            return
        path = Path(self.query_one("#deck-log-path", Input).value.strip()).expanduser()
        typed = self._typed_port()
        if path.exists():
            self.app.push_screen(
                ConfirmScreen(f"{path} exists. Overwrite it with the deck's log?"),
                lambda yes: (
                    self._download_log(path, typed) if yes else self.report(f"not overwritten: {path}")
                ),
            )
            return
        self._download_log(path, typed)

    @work(thread=True, name="deck log", group="deck transfer", exit_on_error=False)
    def _download_log(self, path: Path, typed: str | None) -> None:
        def shown(done: int, total: int) -> None:
            self._emit("progress", "deck-log", done / total if total else 1.0, "")

        client, _port = open_deck(typed, self.app.simulator)
        with client as deck:
            log = decklog.download(deck, shown)
        decklog.write_decklog(log, path)
        lost = f", {log.lost} overwritten before they were read" if log.lost else ""
        self._emit("finished", "deck-log", 1.0, f"{len(log.records)} log records{lost} saved to {path}")

    def progress(self, event: ProgressEvent) -> None:
        bar = self.query_one("#deck-progress", ProgressBar)
        if event.fraction is not None:
            bar.update(total=1.0, progress=event.fraction)
        if event.kind != "progress" and event.message:
            self.report(
                f"{event.task}: {event.message}", "error" if event.kind == "failed" else "information"
            )
