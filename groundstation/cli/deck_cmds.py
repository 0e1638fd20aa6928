"""``groundstation deck ...``: everything done to the deck (Teensy 4.0) from the ground station.

The ``deck`` group owns one subparser; each module in ``DECK_COMMAND_MODULES`` adds its subcommands to
it with ``register(deck_subparsers)``, the same contract as the top-level command modules:
``deck_flash_cmds`` (the Teensy's firmware) and ``deck_client_cmds`` (status, upload, mode, stats, the
flight log, reboot, parity; docs/deck-client.md).
"""

from __future__ import annotations

import argparse

from groundstation.cli import deck_client_cmds, deck_flash_cmds

DECK_COMMAND_MODULES = (deck_flash_cmds, deck_client_cmds)


def register(subparsers: argparse._SubParsersAction) -> None:
    deck = subparsers.add_parser(
        "deck", help="the SNN deck: status, weights upload, modes, flight log, parity, firmware"
    )
    deck_subparsers = deck.add_subparsers(title="deck commands", metavar="DECK_COMMAND")
    deck.set_defaults(handler=lambda _args: _help(deck))
    for module in DECK_COMMAND_MODULES:
        module.register(deck_subparsers)


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 0
