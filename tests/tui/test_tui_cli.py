"""The ``groundstation tui`` command: its options, and the bare ``groundstation`` opening the TUI only at
a terminal. ``--web`` is tested in tests/web/."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from groundstation.cli import main

GROUNDSTATION = Path(sys.executable).with_name("groundstation")


def test_tui_help_lists_its_options():
    out = subprocess.run([str(GROUNDSTATION), "tui", "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for option in ("--uri", "--web", "--host", "--port", "--data"):
        assert option in out.stdout


def test_module_entry_point_takes_the_same_options():
    out = subprocess.run(
        [sys.executable, "-m", "groundstation.cli", "--sim-deck", "tui", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and "--web" in out.stdout


def test_bare_command_without_a_terminal_prints_help(capsys):
    assert main([]) == 0  # pytest's stdin is not a terminal: no TUI may start here
    assert "tui" in capsys.readouterr().out
