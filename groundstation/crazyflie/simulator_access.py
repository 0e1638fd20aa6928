"""What the ground station may ask of a simulator that the CLI (or the TUI's startup) registered.

The core never imports the simulator. Whoever registers one (``crazyflie_sim.register``) passes the value
it returns on to the functions that need it, as a ``SimulatorAccess``; with no simulator registered they
get None and say so in words. Only ``sim://`` URIs are served.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Protocol


class StandaloneDeck(Protocol):
    """A simulated deck running on its own: its USB serial port, and how to stop it."""

    usb: str

    def stop(self) -> None: ...


class SimulatorAccess(Protocol):
    def truth_position(self, uri: str) -> Callable[[], tuple[float, float, float]]:
        """A feed of the true position of the simulated Crazyflie ``uri``."""
        ...

    def deck_port(self, uri: str) -> str:
        """The USB serial port of the deck on the simulated Crazyflie ``uri``."""
        ...

    def start_standalone_deck(self, flash_file: Path) -> StandaloneDeck:
        """A simulated deck with no Crazyflie, its flash kept in ``flash_file``."""
        ...


NO_SIMULATOR = (
    "no simulator is registered in this process: sim:// URIs are served by the groundstation command"
    " (groundstation [--sim-deck] COMMAND ...)"
)
