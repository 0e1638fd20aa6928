"""How a program makes ``sim://N`` reach simulated Crazyflies: ``register(SimOptions(...))``.

The simulator is plugged into cflib the way cflib plugs in its own drivers: one driver class appended to
``cflib.crtp.CLASSES`` (after cflib's own ``init_drivers()``, so the radio, USB and UDP drivers stay
there). Nothing else in the process learns about the simulator, except through the ``SimRegistration``
value that ``register`` returns and its owner passes on: the ground station's core takes it as a
``SimulatorAccess`` (ground-truth positions for the ``sim`` position source, the USB port of a simulated
deck) without importing this package.

Options are explicit values, never environment variables: a child process (the web TUI's sessions) gets
them as command-line switches (``SimOptions.as_cli_args``).
"""

from __future__ import annotations

import atexit
import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cflib.crtp

from crazyflie_sim.crtp.sim_driver import (
    SimDriver,
    SimFleet,
    default_factory,
    parse_sim_uri,
    register_sim_driver,
    unregister_sim_driver,
)
from neurocf_common.errors import UserFacingError


@dataclass(frozen=True)
class SimOptions:
    """What the simulated Crazyflies behind ``sim://N`` carry.

    ``deck``: the SNN firmware patch and ``deck_sim`` (the deck firmware built for this machine) on its
    UART, in real time, loaded with ``weights`` (None: the project's default model, else the deck's
    compiled-in network). ``usd_root``: Crazyflie N carries a µSD-card deck whose card is the directory
    ``usd_root/N``.
    """

    deck: bool = False
    usd_root: Path | None = None
    weights: Path | None = None

    def as_cli_args(self) -> list[str]:
        """The ``groundstation`` switches that give a child process the same options."""
        args = ["--sim-deck"] if self.deck else []
        if self.usd_root is not None:
            args += ["--sim-usd", str(self.usd_root)]
        return args


class SimRegistration:
    """The fleet that ``sim://`` reaches in this process, and what the ground station may ask of it."""

    def __init__(self, fleet: SimFleet, options: SimOptions) -> None:
        self.fleet = fleet
        self.options = options

    def truth_position(self, uri: str) -> Callable[[], tuple[float, float, float]]:
        """A feed of the true position of the simulated Crazyflie ``uri`` (for position source ``sim``)."""
        sim = self.fleet.sim(_index(uri))
        return lambda: tuple(float(v) for v in sim.true_state().position)

    def deck_port(self, uri: str) -> str:
        """The USB serial pty of the deck on the flying simulated Crazyflie ``uri``."""
        from crazyflie_sim.deck.fleet import deck_usb_port

        return deck_usb_port(self.fleet, _index(uri))

    def start_standalone_deck(self, flash_file: Path):
        """A ``deck_sim`` on its own (no Crazyflie): the process, with ``.usb`` (its port) and ``.stop()``."""
        from crazyflie_sim.deck.sim_process import DeckSim

        return DeckSim.start(flash_file)

    def close(self) -> None:
        self.fleet.close()


def _index(uri: str) -> int:
    if not uri.startswith("sim://"):
        raise UserFacingError(f"{uri} is not a simulated Crazyflie (sim://N)")
    try:
        return parse_sim_uri(uri)
    except ValueError as exc:
        raise UserFacingError(str(exc)) from exc


def _registered_driver() -> type[SimDriver] | None:
    return next((cls for cls in cflib.crtp.CLASSES if issubclass(cls, SimDriver)), None)


def registered() -> SimRegistration | None:
    """The registration whose driver cflib holds now, if any."""
    found = getattr(_registered_driver(), "registration", None)
    return found if isinstance(found, SimRegistration) else None


def register(options: SimOptions = SimOptions()) -> SimRegistration:
    """Make ``sim://`` reach a fleet built with ``options``, through cflib's driver list.

    Called again with the same options (a program that runs several commands in one process), it
    returns the registration in force, so its simulated Crazyflies keep flying across the calls; with
    other options it closes that fleet and registers a new one. A fleet a program attached itself
    (``register_sim_driver``) is kept for the default options. The fleet is closed at exit."""
    driver = _registered_driver()
    current = registered()
    if current is not None and current.options == options:
        return current
    if driver is not None and current is None and options == SimOptions():
        adopted = SimRegistration(driver.fleet, options)
        driver.registration = adopted
        return adopted
    if driver is not None:
        driver.fleet.close()
    cflib_logger = logging.getLogger("cflib")
    if not any(isinstance(h, logging.NullHandler) for h in cflib_logger.handlers):
        cflib_logger.addHandler(logging.NullHandler())
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()  # cflib's own drivers first: appending ours must not hide them
    if options.deck:
        from crazyflie_sim.deck.fleet import deck_factory

        factory = deck_factory(weights=options.weights, usd_root=options.usd_root)
    else:
        factory = functools.partial(default_factory, usd_root=options.usd_root)
    fleet = SimFleet(factory)
    registration = SimRegistration(fleet, options)
    register_sim_driver(fleet, registration)
    # The simulators' threads are daemons: stop them (then their deck_sim processes) before the
    # interpreter tears down, so none steps a half-finalised process or a deck already gone.
    atexit.register(fleet.close)
    return registration


def unregister() -> None:
    """Close every simulated fleet cflib can reach and take the ``sim://`` driver out of its list."""
    for cls in list(cflib.crtp.CLASSES):
        if issubclass(cls, SimDriver):
            fleet = getattr(cls, "fleet", None)
            if fleet is not None:
                fleet.close()
    unregister_sim_driver()
