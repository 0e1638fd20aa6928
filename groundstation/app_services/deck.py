"""The deck tab's status snapshot over ``DeckClient`` (the same figures ``groundstation deck status``
prints), as lines for the UI. Uploading is ``groundstation.deck.upload.upload_verified`` and the log
``groundstation.deck.decklog``; nothing here repeats them."""

from __future__ import annotations

from dataclasses import dataclass

from groundstation.crazyflie.simulator_access import SimulatorAccess
from groundstation.deck.ports import choose_deck_port
from neurocf_common.protocols import usb
from neurocf_common.protocols.usb_client import DeckClient


@dataclass(frozen=True)
class DeckStatus:
    port: str
    identity: usb.Identity
    stats: usb.Stats

    def lines(self) -> list[str]:
        i, s = self.identity, self.stats
        slot = "default (compiled in)" if i.active_slot == usb.SLOT_DEFAULT else "stored"
        return [
            f"port {self.port}",
            f"firmware {i.firmware[0]}.{i.firmware[1]}  USB protocol v{i.usb_version}"
            f"  UART protocol v{i.uart_version}  compiled shape P, I, D = {tuple(i.n_units)}",
            f"mode {usb.MODE_NAMES.get(i.mode, i.mode)}  active weights {slot}  generation {i.generation}",
            f"runs {i.weights_text}",
            f"blob {i.blob_size} bytes  CRC 0x{i.blob_crc:08X}  model {i.model_id.hex()}",
            f"frames good {s.frames_good} bad {s.frames_bad} late {s.frames_late}  timeouts {s.timeouts}"
            f"  resets {s.resets}",
            f"steps {s.steps}  overruns {s.overruns}  loop min/mean/max {s.loop_min_ns}/{s.loop_mean_ns}/"
            f"{s.loop_max_ns} ns  uptime {s.uptime_ms / 1000:.1f} s",
        ]


def read_status(deck: DeckClient, port: str) -> DeckStatus:
    return DeckStatus(port, deck.identify(), deck.stats())


def open_deck(typed_port: str | None, simulator: SimulatorAccess | None = None) -> tuple[DeckClient, str]:
    """The deck the port field names (a device, ``sim://N``, or empty: the one Teensy present), opened;
    returns the client (a context manager) and the port it resolved to."""
    port = choose_deck_port(typed_port, simulator=simulator)
    return DeckClient.open(port), port
