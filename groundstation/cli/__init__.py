"""The ``groundstation`` command line.

Each subcommand group lives in its own module with a ``register(subparsers)`` function that adds its
parsers and binds each to a handler via ``set_defaults(handler=...)``. The handler takes the parsed
arguments and returns the process exit code. The list of modules below is explicit on purpose: there is
no registry to discover, and reading this file tells you every command that exists.

One error path (``main``): a ``UserFacingError``, and every expected failure (``OSError``,
``UnicodeDecodeError``, ``yaml.YAMLError``, ``ValueError``), is one line on stderr naming the file and the
remedy, exit code 2; Ctrl-C outside a command's own handling is 130; anything else is a bug: one line
with the path of its saved traceback (``traceback_dir()``, else the temporary directory), exit code 3.
``--debug`` prints the full traceback as well.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

import yaml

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
from neurocf_common.cancel import Cancelled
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
    parser.add_argument(
        "--debug", action="store_true", help="print the full traceback of any failure (else one line)"
    )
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
            tui_args = parser.parse_args(["tui"])
            tui_args.simulator = args.simulator
            return tui_cmd.run(tui_args)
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
    except Cancelled as exc:  # a task stopped through its CancelToken (a signal) and said so
        print(f"stopped: {exc.reason}", file=sys.stderr)
        return 130
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ValueError) as exc:  # bad input or environment
        if args.debug:
            traceback.print_exc()
        print(f"error: {expected_failure(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - a bug: one line and the traceback kept in a file
        if args.debug:
            traceback.print_exc()
        saved = save_traceback(exc)
        where = f"; the traceback is in {saved}" if saved else ""
        print(
            f"error: unexpected {type(exc).__name__}: {exc}{where} (please report it; --debug prints it)",
            file=sys.stderr,
        )
        return 3


def expected_failure(exc: BaseException) -> str:
    """One line for a failure the user can fix: what went wrong, with which file, and what to do."""
    if isinstance(exc, OSError):
        name = exc.filename or ""
        reason = exc.strerror or str(exc)
        remedy = {
            errno.ENOSPC: "free some space or choose another output",
            errno.EROFS: "choose an output on a writable file system",
            errno.EACCES: "check its permissions",
            errno.EPERM: "check its permissions",
            errno.ENOENT: "check the path",
            errno.EISDIR: "give a file, not a directory",
            errno.ENOTDIR: "check the path",
            errno.ELOOP: "the path is a symbolic link loop; fix the link",
        }.get(exc.errno, "check the file and try again")
        return f"{name}: {reason}; {remedy}" if name else f"{reason}; {remedy}"
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8"
    if isinstance(exc, yaml.YAMLError):
        return f"not valid YAML: {' '.join(str(exc).split())}; fix the file"
    return f"{' '.join(str(exc).split()) or type(exc).__name__}; check the input"


def traceback_dir() -> Path:
    """Where unexpected tracebacks are kept: neuro-crazyflie/tracebacks under $XDG_STATE_HOME (default
    ~/.local/state)."""
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "neuro-crazyflie" / "tracebacks"


def save_traceback(exc: BaseException) -> Path | None:
    """The traceback of ``exc`` in a new file under ``traceback_dir()`` (else the temporary directory)."""
    text = "".join(traceback.format_exception(exc))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for folder in (traceback_dir(), Path(tempfile.gettempdir()) / "neuro-crazyflie-tracebacks"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            handle, name = tempfile.mkstemp(prefix=f"{stamp}-", suffix=".txt", dir=folder)
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                stream.write(text)
            return Path(name)
        except OSError:
            continue
    return None


if __name__ == "__main__":  # pragma: no cover - `python -m groundstation.cli`
    sys.exit(main())
