"""``groundstation deck flash-firmware FILE.hex``: write the deck firmware to its Teensy 4.0."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groundstation.deck.flash import flash


def register(deck_subparsers: argparse._SubParsersAction) -> None:
    parser = deck_subparsers.add_parser(
        "flash-firmware", help="flash a deck firmware .hex onto the Teensy 4.0 (teensy_loader_cli)"
    )
    parser.add_argument("hex", type=Path, metavar="FILE.hex", help="the deck firmware, Intel HEX")
    parser.add_argument(
        "--timeout", type=float, default=20.0, help="seconds to wait for the Teensy's bootloader (default 20)"
    )
    parser.set_defaults(handler=_flash)


def _flash(args: argparse.Namespace) -> int:
    def show(event) -> None:
        percent = f"{event.fraction * 100:5.1f} % " if event.fraction is not None else ""
        print(f"flash: {percent}{event.message}", file=sys.stderr)

    image = flash(args.hex, timeout_s=args.timeout, progress=show)
    print(f"flashed {args.hex} ({image.data_bytes} bytes at 0x{image.start:08X})")
    return 0
