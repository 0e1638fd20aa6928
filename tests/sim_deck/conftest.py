"""Fixtures for the deck-in-the-loop tests: a simulated Crazyflie with deck_sim behind its patch."""

from __future__ import annotations

import pytest

from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights
from crazyflie_sim.deck.sim_process import DECK_SIM
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig


@pytest.fixture(scope="session")
def deck_sim_binary():
    if not DECK_SIM.is_file():
        pytest.skip(f"{DECK_SIM} is not built (make -C deck_firmware host)")
    return DECK_SIM


@pytest.fixture
def deck_cf(deck_sim_binary):
    """(cf, deck): a lock-step SimCrazyflie (seed 0) with deck_sim flying the project's default weights
    (the deck's compiled-in ones when models/default is absent)."""
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=0)
    deck = DeckInTheLoop.start(cf, weights=default_weights())
    yield cf, deck
    deck.close()
