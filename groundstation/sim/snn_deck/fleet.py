"""Simulated Crazyflies that carry the SNN deck: the firmware patch flashed and ``deck_sim`` (the real
deck firmware on the host) on the simulated UART in real time, loaded with the project's default model.

``deck_factory()`` is a ``SimFleet`` factory: ``register_sim_driver(SimFleet(deck_factory()))`` makes every
``sim://N`` such a Crazyflie, which is what the README's run command flies. The patch starts with the SNN
switched off (as on a real Crazyflie), so the stock PID flies until ``snn_ctl.enable`` is set.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from groundstation.sim.firmware.config import SimConfig
from groundstation.sim.firmware.crazyflie import SimCrazyflie
from groundstation.sim.runner import RealtimeRunner
from groundstation.sim.snn_deck.bridge import DeckInTheLoop, default_weights


class _DeckAndRunner:
    """What the fleet stops when it closes: the real-time runner first, then the deck process."""

    def __init__(self, runner: RealtimeRunner, deck: DeckInTheLoop) -> None:
        self.runner, self.deck = runner, deck

    def stop(self) -> None:
        self.runner.stop()
        self.deck.close()


def deck_factory(weights: Path | None = None) -> Callable[[int], tuple[SimCrazyflie, _DeckAndRunner]]:
    """A fleet factory: Crazyflie N (seeded with N) with the patch and a real-time deck_sim."""

    def make(index: int) -> tuple[SimCrazyflie, _DeckAndRunner]:
        sim = SimCrazyflie(SimConfig(teensy_deck=True), seed=index)
        deck = DeckInTheLoop.start(sim, mode="realtime", weights=weights or default_weights())
        try:
            runner = RealtimeRunner(sim).start()
        except BaseException:
            deck.close()
            raise
        return sim, _DeckAndRunner(runner, deck)

    return make
