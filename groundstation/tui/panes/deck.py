"""Deck tab: the SNN deck's port, firmware and protocol versions, active slot, blob CRC and statistics;
flash its firmware, upload weights (with progress and verification) and download its flight log. Each
overwrite asks first.

The port: connected to ``sim://N`` whose simulated Crazyflie carries a deck (``groundstation --sim-deck``),
the field is filled with ``sim://N``, which ``choose_deck_port`` resolves to that flying deck's USB pty, so
an upload reaches the controller in the loop. Without ``--sim-deck``, ``Start separate deck_sim`` runs a
``deck_sim`` of its own (not in any flight loop) and fills in its USB pty."""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Input, Label, ProgressBar, Static

from groundstation.app_services.deck import open_deck, read_status
from groundstation.crazyflie.simulator_access import NO_SIMULATOR
from groundstation.deck import decklog
from groundstation.deck.flash import flash, validate_hex
from groundstation.deck.upload import upload_verified
from groundstation.deck.weights import deck_weights
from groundstation.tui.confirm import ConfirmScreen
from groundstation.tui.messages import TaskProgress
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressEvent


class DeckPane(Vertical):
    TASKS = ("flash", "upload", "deck-log")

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

    def on_button_pressed(self, event: Button.Pressed) -> None:
        handlers = {
            "deck-status-button": self.refresh_status,
            "deck-sim-button": self.start_sim,
            "deck-upload-button": self.upload,
            "deck-flash-button": self.flash_firmware,
            "deck-log-button": self.download_log,
        }
        if event.button.id in handlers:
            event.stop()
            handlers[event.button.id]()

    def link_up(self, uri: str) -> None:
        """Offer the deck on the simulated Crazyflie just connected to (``sim://N`` with ``--sim-deck``),
        unless the port field names another port."""
        typed = self._typed_port()
        if not uri.startswith("sim://") or (typed and not typed.startswith("sim://")):
            return

        def work() -> None:
            try:
                if self.app.simulator is None:
                    raise UserFacingError(NO_SIMULATOR)
                usb = self.app.simulator.deck_port(uri)
            except UserFacingError as exc:
                self.app.call_from_thread(self._where, f"{exc} (or use Start separate deck_sim)")
                return
            self.app.call_from_thread(self._flying_deck, uri, usb)

        self.app.run_task("deck port", work, group="deck", exclusive=True)

    def _flying_deck(self, uri: str, usb: str) -> None:
        self.query_one("#deck-port", Input).value = uri
        self._where(f"port {uri}: the deck on the flying simulated Crazyflie {uri} (its USB serial {usb})")
        self.refresh_status()

    def _where(self, text: str) -> None:
        self.query_one("#deck-where", Static).update(text)

    def offer_weights(self, path: Path) -> None:
        """Fill in weights just exported, unless the field holds something the user typed."""
        field = self.query_one("#deck-weights", Input)
        if field.value.strip() in ("", self.offered_weights):
            field.value = self.offered_weights = str(path)

    def start_sim(self) -> None:
        if self.deck_sim is not None:
            self.app.report(f"the simulated deck already runs on {self.deck_sim.usb}")
            return
        flash_file = self.app.data_root / "deck-sim" / "flash.bin"
        flash_file.parent.mkdir(parents=True, exist_ok=True)

        def work() -> None:
            if self.app.simulator is None:
                raise UserFacingError(NO_SIMULATOR)
            sim = self.app.simulator.start_standalone_deck(flash_file)
            self.deck_sim = sim
            self.app.call_from_thread(self._sim_started, sim.usb)

        self.app.run_task("deck-sim", work, exclusive=True)

    def _sim_started(self, usb_path: str) -> None:
        self.query_one("#deck-port", Input).value = usb_path
        self._where(f"a separate deck_sim on {usb_path}: no Crazyflie flies with it")
        self.app.report(f"simulated deck running; its USB serial is {usb_path}")
        self.refresh_status()

    def refresh_status(self) -> None:
        typed = self._typed_port()

        def work() -> None:
            client, port = open_deck(typed, self.app.simulator)
            with client as deck:
                status = read_status(deck, port)
            self.app.call_from_thread(self._show_status, status)

        self.app.run_task("deck status", work, group="deck", exclusive=True)

    def _show_status(self, status) -> None:
        self.last_status = status
        self.query_one("#deck-status", Static).update("\n".join(status.lines()))

    def _emit(self, kind: str, task: str, fraction: float | None, message: str) -> None:
        self.app.post_message(TaskProgress(ProgressEvent(kind, task, fraction, message)))

    def upload(self) -> None:
        spec = self.query_one("#deck-weights", Input).value.strip() or None
        typed = self._typed_port()

        def confirmed(yes: bool | None) -> None:
            if not yes:
                self.app.report("upload cancelled")
                return

            def work() -> None:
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
                self.app.call_from_thread(self._show_status, status)

            self.app.run_task("upload", work, group="deck", exclusive=True)

        self.app.push_screen(
            ConfirmScreen(
                f"Upload {spec or 'the default model'} to the deck? It overwrites the deck's inactive slot,"
                " which then becomes the active weights."
            ),
            confirmed,
        )

    def flash_firmware(self) -> None:
        hex_path = Path(self.query_one("#deck-hex", Input).value.strip())
        try:
            image = validate_hex(hex_path)
        except Exception as exc:  # noqa: BLE001 - shown as the reason nothing was flashed
            self.app.report(f"flash: {exc}", "error")
            return

        def confirmed(yes: bool | None) -> None:
            if not yes:
                self.app.report("flash cancelled")
                return

            def work() -> None:
                flash(hex_path, progress=lambda e: self.app.post_message(TaskProgress(e)))
                self._emit("finished", "flash", 1.0, f"flashed {hex_path}")

            self.app.run_task("flash", work, group="deck", exclusive=True)

        self.app.push_screen(
            ConfirmScreen(
                f"Flash {hex_path} ({image.data_bytes} bytes) onto the Teensy? It overwrites the deck's "
                "firmware."
            ),
            confirmed,
        )

    def download_log(self) -> None:
        path = Path(self.query_one("#deck-log-path", Input).value.strip()).expanduser()
        typed = self._typed_port()

        def shown(done: int, total: int) -> None:
            self._emit("progress", "deck-log", done / total if total else 1.0, "")

        def work() -> None:
            client, _port = open_deck(typed, self.app.simulator)
            with client as deck:
                log = decklog.download(deck, shown)
            decklog.write_decklog(log, path)
            lost = f", {log.lost} overwritten before they were read" if log.lost else ""
            self._emit("finished", "deck-log", 1.0, f"{len(log.records)} log records{lost} saved to {path}")

        def run() -> None:
            self.app.run_task("deck log", work, group="deck", exclusive=True)

        if path.exists():
            self.app.push_screen(
                ConfirmScreen(f"{path} exists. Overwrite it with the deck's log?"),
                lambda yes: run() if yes else self.app.report(f"not overwritten: {path}"),
            )
            return
        run()

    def progress(self, event: ProgressEvent) -> None:
        bar = self.query_one("#deck-progress", ProgressBar)
        if event.fraction is not None:
            bar.update(total=1.0, progress=event.fraction)
        if event.kind != "progress" and event.message:
            self.app.report(
                f"{event.task}: {event.message}", "error" if event.kind == "failed" else "information"
            )
