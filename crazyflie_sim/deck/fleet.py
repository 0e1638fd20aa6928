"""Simulated Crazyflies that carry the SNN deck: the firmware patch flashed and ``deck_sim`` (the real
deck firmware on the host) on the simulated UART in real time, loaded with the project's default model.

``deck_factory()`` is a ``SimFleet`` factory: ``register_sim_driver(SimFleet(deck_factory()))`` makes every
``sim://N`` such a Crazyflie, which is what the README's run command flies. The patch starts with the SNN
switched off (as on a real Crazyflie), so the stock PID flies until ``snn_ctl.enable`` is set.

``usd_root``: each Crazyflie also carries the µSD-card deck, its card the directory ``usd_root/N`` (created;
put a ``config.txt`` there, docs/simulator.md "µSD card"). ``deck_usb_port(fleet, N)``: the USB serial pty
of Crazyflie N's ``deck_sim``, where the ground station's deck client reaches the deck (``--port sim://N``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from crazyflie_sim.crtp.sim_driver import SimFleet
from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.firmware.usd import card_dir
from crazyflie_sim.sim_time import RealtimeRunner
from neurocf_common.errors import UserFacingError


class _DeckAndRunner:
    """What the fleet stops when it closes: the real-time runner first, then the deck process."""

    def __init__(self, runner: RealtimeRunner, deck: DeckInTheLoop) -> None:
        self.runner, self.deck = runner, deck

    @property
    def usb_port(self) -> str:
        return self.deck.deck_sim.usb

    def stop(self) -> None:
        self.runner.stop()
        self.deck.close()


def deck_factory(
    weights: Path | None = None, usd_root: Path | None = None
) -> Callable[[int], tuple[SimCrazyflie, _DeckAndRunner]]:
    """A fleet factory: Crazyflie N (seeded with N) with the patch and a real-time deck_sim (and the µSD
    card ``usd_root/N`` when ``usd_root`` is given)."""

    def make(index: int) -> tuple[SimCrazyflie, _DeckAndRunner]:
        card = card_dir(usd_root, index) if usd_root is not None else None
        sim = SimCrazyflie(SimConfig(teensy_deck=True, usd_dir=card), seed=index)
        deck = DeckInTheLoop.start(sim, mode="realtime", weights=weights or default_weights())
        try:
            runner = RealtimeRunner(sim).start()
        except BaseException:
            deck.close()
            raise
        return sim, _DeckAndRunner(runner, deck)

    return make


def deck_usb_port(fleet: SimFleet, index: int) -> str:
    """The USB serial pty of ``deck_sim`` on the fleet's Crazyflie ``index`` (started on first use)."""
    fleet.link(index)
    runner = fleet.runner(index)
    if not isinstance(runner, _DeckAndRunner):
        raise UserFacingError(
            f"sim://{index} carries no simulated deck: run the command with groundstation --sim-deck"
        )
    return runner.usb_port
