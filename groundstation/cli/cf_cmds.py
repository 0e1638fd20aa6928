"""``groundstation cf flash FILE [--uri URI]``: flash the (patched) Crazyflie firmware over the radio."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groundstation.crazyflie.flash import FlashProgress, flash_crazyflie

DEFAULT_URI = "radio://0/80/2M/E7E7E7E7E7"


def register(subparsers: argparse._SubParsersAction) -> None:
    cf = subparsers.add_parser("cf", help="the Crazyflie itself: flash its firmware")
    cf_subparsers = cf.add_subparsers(title="cf commands", metavar="CF_COMMAND")
    cf.set_defaults(handler=lambda _args: cf.print_help() or 0)
    flash = cf_subparsers.add_parser(
        "flash", help="flash cf2.bin (or a release .zip) through cflib's bootloader (warm boot)"
    )
    flash.add_argument("file", type=Path, metavar="FILE", help="cf2.bin of the patched firmware, or a .zip")
    flash.add_argument("--uri", default=DEFAULT_URI, help=f"the Crazyflie's link (default {DEFAULT_URI})")
    flash.set_defaults(handler=_flash)


def _flash(args: argparse.Namespace) -> int:
    tty = sys.stderr.isatty()
    shown = {"line": ""}

    def show(p: FlashProgress) -> None:
        line = f"flash [{'#' * (p.percent * 30 // 100):<30}] {p.percent:3d} % {p.message}"
        if tty:
            print(f"\r{line[:120]:<120}", end="", file=sys.stderr, flush=True)
        elif p.message != shown["line"]:  # a log gets one line per stage, not one per page
            print(line, file=sys.stderr)
        shown["line"] = p.message

    try:
        image = flash_crazyflie(args.uri, args.file, progress=show)
    finally:
        if tty:
            print(file=sys.stderr)
    print(
        f"flashed {image.path} ({image.size} bytes) to the Crazyflie at {args.uri}; it runs the new firmware"
    )
    return 0
