"""``groundstation tui [--uri URI] [--web [--host H] [--port P]]``: the Textual ground station.

Textual is imported only when the command runs, so the rest of the CLI (and the core) never loads it.
``--web`` serves the same app to a browser through textual-serve, on 127.0.0.1 unless ``--host`` says
otherwise: each browser session starts ``python -m groundstation.cli [--sim-deck ...] tui`` with the same
arguments.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from groundstation.cli.sim_registration import sim_options
from groundstation.crazyflie.link import DEFAULT_TIMEOUT_S

DEFAULT_WEB_PORT = 8000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--uri", default=None, help="URI to connect to at start (sim://0 for the simulator)")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds to wait for a link")
    parser.add_argument(
        "--data", type=Path, default=None, help="folder for datasets, models, flights (default: current)"
    )
    parser.add_argument("--web", action="store_true", help="serve the TUI to a browser (textual-serve)")
    parser.add_argument("--host", default="127.0.0.1", help="address --web listens on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=DEFAULT_WEB_PORT, help="port --web listens on")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("tui", help="the terminal ground station (also served to a browser)")
    add_arguments(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.web:
        return _serve(args)
    from groundstation.tui.app import GroundStationApp

    app = GroundStationApp(
        uri=args.uri,
        timeout_s=args.timeout,
        data_root=args.data,
        autoconnect=args.uri is not None,
        simulator=getattr(args, "simulator", None),
    )
    app.run()
    return int(app.return_code or 0)


def _serve(args: argparse.Namespace) -> int:
    from textual_serve.server import Server

    # each browser session is a new process running `groundstation tui`, with the simulator's options
    command = [sys.executable, "-m", "groundstation.cli", *sim_options(args).as_cli_args(), "tui"]
    command += ["--timeout", str(args.timeout)]
    if args.uri:
        command += ["--uri", args.uri]
    if args.data:
        command += ["--data", str(args.data.resolve())]
    Server(
        shlex.join(command), host=args.host, port=args.port, title="neuro-crazyflie ground station"
    ).serve()
    return 0
