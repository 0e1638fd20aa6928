"""``groundstation tui [--uri URI] [--web [--host H] [--port P] [--allow-remote]]``: the Textual ground
station.

Textual is imported only when the command runs, so the rest of the CLI (and the core) never loads it.
``--web`` serves the same app to one browser tab at a time (``groundstation/webtui.py``: a token, the
Origin checked, the flight landed when the tab goes away), on 127.0.0.1 unless ``--host`` says otherwise;
a host other machines can reach needs ``--allow-remote``. The tab's session runs the command
``_tui_command`` builds: ``python -m groundstation.cli [--sim-deck ...] tui --web-session`` with the same
options.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groundstation.cli.sim_registration import sim_options
from groundstation.crazyflie.link import DEFAULT_TIMEOUT_S
from neurocf_common.errors import UserFacingError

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
    parser.add_argument(
        "--allow-remote",
        action="store_true",
        help="let --web listen on a --host other machines can reach (the printed token is still required)",
    )
    # the process --web starts for one browser tab (it lands a flight when the tab goes away)
    parser.add_argument("--web-session", action="store_true", help=argparse.SUPPRESS)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("tui", help="the terminal ground station (also served to a browser)")
    add_arguments(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.web:
        return _serve(args)
    from groundstation.tui.app import GroundStationApp

    driver_class = None
    if getattr(args, "web_session", False):
        from groundstation.tui.web_driver import SessionWebDriver

        driver_class = SessionWebDriver
    app = GroundStationApp(
        uri=args.uri,
        timeout_s=args.timeout,
        data_root=args.data,
        autoconnect=args.uri is not None,
        simulator=getattr(args, "simulator", None),
        driver_class=driver_class,
    )
    app.run()
    return int(app.return_code or 0)


def _tui_command(args: argparse.Namespace) -> list[str]:
    """The command line of the TUI process that serves one browser tab: the same options as this one,
    the simulator's included (a new process: they travel as switches)."""
    command = [sys.executable, "-m", "groundstation.cli", *sim_options(args).as_cli_args(), "tui"]
    command += ["--web-session", "--timeout", str(args.timeout)]
    if args.uri:
        command += ["--uri", args.uri]
    if args.data:
        command += ["--data", str(args.data.resolve())]
    return command


def check_web_host(args: argparse.Namespace) -> None:
    from groundstation.webtui import is_loopback

    if not 1 <= args.port <= 65535:
        raise UserFacingError(f"--port {args.port}: choose a port between 1 and 65535")
    if not is_loopback(args.host) and not args.allow_remote:
        raise UserFacingError(
            f"--host {args.host} would let other machines reach the ground station, which flies; "
            "add --allow-remote to mean it (the printed token is still required)"
        )


def _serve(args: argparse.Namespace) -> int:
    check_web_host(args)
    from groundstation.webtui import WebTui

    server = WebTui(_tui_command(args), host=args.host, port=args.port, allow_remote=args.allow_remote)
    print(f"groundstation tui --web: serving the ground station on {args.host}:{args.port}", flush=True)
    if args.allow_remote:
        print(
            "  --allow-remote: other machines may connect, over plain HTTP (anyone who can read the "
            "traffic can read the token); the token is still required",
            flush=True,
        )
    print("  open it with its token (one tab at a time; closing the tab lands a flight):", flush=True)
    print(f"    {server.url}", flush=True)
    print("  Ctrl-C stops it (a flight lands first)", flush=True)
    try:
        server.serve()
    except OSError as exc:
        raise UserFacingError(f"--web on {args.host}:{args.port}: {exc.strerror or exc}") from exc
    return 0
