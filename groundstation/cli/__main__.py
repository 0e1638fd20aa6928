"""``python -m groundstation.cli ...``: the ``groundstation`` command (the web TUI starts its sessions so)."""

import sys

from groundstation.cli import main

sys.exit(main())
