"""The one place where the ground station plugs the simulator in: ``--sim-deck`` / ``--sim-usd`` become a
``crazyflie_sim.SimOptions`` and a registration with cflib, whose access the handlers pass to the core.

The core never imports the simulator (an import-linter contract); the CLI (also ``python -m
groundstation.cli``, which the web TUI's sessions run) calls ``register_simulator`` once, before any link
opens.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import crazyflie_sim


def add_sim_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sim-deck",
        action="store_true",
        help="sim:// Crazyflies carry the SNN firmware patch and the simulated deck (deck_sim, real time)",
    )
    parser.add_argument(
        "--sim-usd",
        type=Path,
        metavar="DIR",
        help="sim:// Crazyflie N carries a µSD-card deck, its card the directory DIR/N (with config.txt)",
    )


def sim_options(args: argparse.Namespace) -> crazyflie_sim.SimOptions:
    usd = getattr(args, "sim_usd", None)
    return crazyflie_sim.SimOptions(
        deck=bool(getattr(args, "sim_deck", False)), usd_root=usd.resolve() if usd is not None else None
    )


def register_simulator(args: argparse.Namespace) -> crazyflie_sim.SimRegistration:
    """Register ``sim://`` for the options in ``args``; the result is what handlers pass as ``simulator``."""
    return crazyflie_sim.register(sim_options(args))
