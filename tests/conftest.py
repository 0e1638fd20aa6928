"""Fixtures shared by the whole suite.

The real flight data of the paper's authors lives beside the project in
``../shared/data`` and is never copied into it. Tests that need it take the
``shared_data`` fixture, which skips with a clear reason when it is absent, so a
fresh clone without it still passes.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


def shared_data_dir() -> Path:
    """Where the authors' data is expected (override with NEURO_CF_SHARED_DATA)."""
    override = os.environ.get("NEURO_CF_SHARED_DATA")
    return Path(override) if override else REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def deck_host() -> Path:
    """deck_firmware/build/host (deck_sim, deck_replay, unit tests) after `make host`, fast if up to date."""
    deck_dir = REPO_ROOT / "deck_firmware"
    subprocess.run(["make", "-s", "-C", str(deck_dir), "host"], check=True, capture_output=True)
    return deck_dir / "build" / "host"


@pytest.fixture(scope="session")
def blobgen():
    """deck_firmware/scripts/deck_blobgen.py as a module (the deck's own blob writer)."""
    path = REPO_ROOT / "deck_firmware" / "scripts" / "deck_blobgen.py"
    spec = importlib.util.spec_from_file_location("deck_blobgen", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not (path / "README.md").is_file():
        pytest.skip(f"real flight data not present at {path} (see docs/architecture.md)")
    return path


@pytest.fixture(autouse=True, scope="module")
def _close_simulators_after_each_module():
    """Simulated Crazyflies that ``sim://`` reached run in real-time threads until their fleet closes; the
    fleet lives as long as its cflib driver is registered. Left running across modules they add up and
    starve later real-time tests of CPU (a flight's telemetry then stalls), so each module ends with the
    registered fleet closed and the driver unregistered; the next ``sim://`` user gets a fresh one."""
    yield
    from crazyflie_sim.registration import unregister

    unregister()


@pytest.fixture
def simulator():
    """``sim://`` registered with cflib as the CLI registers it (stock firmware, no deck), the way a
    program that calls the core directly must do it; the registration is what the core takes as its
    ``simulator``."""
    from crazyflie_sim.registration import register

    return register()
