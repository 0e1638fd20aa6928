"""Fixtures of the deck-client tests: deck_sim over its ptys, blobs of the deck's shape and of another."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from crazyflie_sim.deck.sim_process import DeckSim
from groundstation.deck.weights import DeckWeights, deck_weights
from training.snn.blob import read_blob, write_blob

REPO_ROOT = Path(__file__).resolve().parents[2]
DECK_DIR = REPO_ROOT / "deck_firmware"


@pytest.fixture(scope="session")
def default_weights() -> DeckWeights:
    return deck_weights(None)


@pytest.fixture(scope="session")
def other_weights(default_weights) -> DeckWeights:
    """The default network with another generator seed: same shape, different blob and CRC."""
    params = dataclasses.replace(default_weights.params, rng_seed=default_weights.params.rng_seed + 1)
    return DeckWeights("reseeded", write_blob(params), params)


@pytest.fixture(scope="session")
def small_blob_path(tmp_path_factory, blobgen) -> Path:
    """A valid blob of a shape the deck is not compiled for (40, 40, 80)."""
    path = tmp_path_factory.mktemp("blobs") / "small.snnw"
    path.write_bytes(blobgen.test_blob(units=(40, 40, 80)))
    assert read_blob(path.read_bytes()).n_units == (40, 40, 80)
    return path


@pytest.fixture
def sim(deck_host, tmp_path):
    with DeckSim.start(tmp_path / "flash.bin", lockstep_us=2000) as s:
        yield s
