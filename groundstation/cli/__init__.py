"""The ``groundstation`` command line.

Each subcommand group lives in its own module with a ``register(subparsers)`` function that adds its
parsers and binds each to a handler via ``set_defaults(handler=...)``. The handler takes the parsed
arguments and returns the process exit code. The list of modules below is explicit on purpose: there is
no registry to discover, and reading this file tells you every command that exists.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from crazyflie_sim import commands as sim_cmds
from flightlab import commands as lab_cmds
from groundstation import __version__
from groundstation.cli import (
    bench_cmds,
    cf_cmds,
    data_cmds,
    deck_cmds,
    doctor_cmd,
    eval_cmds,
    experiment_cmds,
    flight_cmds,
    model_cmds,
    nir_cmds,
    record_cmds,
    train_cmds,
    tui_cmd,
)
from groundstation.cli.sim_registration import add_sim_arguments, register_simulator
from neurocf_common.errors import UserFacingError

COMMAND_MODULES = (
    doctor_cmd,
    data_cmds,
    model_cmds,
    nir_cmds,
    train_cmds,
    eval_cmds,
    experiment_cmds,
    flight_cmds,
    deck_cmds,
    sim_cmds,  # the simulator's own commands (crazyflie_sim/commands.py)
    lab_cmds,  # headless flights on the simulator (flightlab/commands.py)
    bench_cmds,
    record_cmds,
    cf_cmds,
    tui_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="groundstation",
        description="Neuromorphic rate control for the Crazyflie: datasets, training, deck, flight tests.",
        # a subcommand's option (scan --sim) must never be taken for an abbreviation of a global switch
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    add_sim_arguments(parser)
    subparsers = parser.add_subparsers(title="commands", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # sim:// reaches simulated Crazyflies with these options; handlers pass `args.simulator` to the core
    args.simulator = register_simulator(args)
    handler = getattr(args, "handler", None)
    if handler is None:
        if sys.stdin.isatty() and sys.stdout.isatty():  # a person at a terminal: open the TUI
            return tui_cmd.run(parser.parse_args(["tui"]))
        parser.print_help()
        return 0
    try:
        return int(handler(args) or 0)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover - `python -m groundstation.cli`
    sys.exit(main())
