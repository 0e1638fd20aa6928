"""``python -m groundstation.tui [--uri URI]``: the process that ``groundstation tui --web`` serves."""

from __future__ import annotations

import sys

from groundstation.cli.tui_cmd import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
