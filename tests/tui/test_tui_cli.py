"""The ``groundstation tui`` command: its options, the bare ``groundstation`` opening the TUI only at a
terminal, and ``--web`` serving the app page over HTTP on 127.0.0.1."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.request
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
        [sys.executable, "-m", "groundstation.tui", "--help"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0 and "--web" in out.stdout


def test_bare_command_without_a_terminal_prints_help(capsys):
    assert main([]) == 0  # pytest's stdin is not a terminal: no TUI may start here
    assert "tui" in capsys.readouterr().out


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_web_serves_the_app_page_on_localhost(tmp_path):
    port = free_port()
    server = subprocess.Popen(
        [str(GROUNDSTATION), "tui", "--web", "--port", str(port), "--data", str(tmp_path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        page, deadline = "", time.monotonic() + 120  # a hang guard
        while time.monotonic() < deadline and not page:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as response:
                    page = response.read().decode()
            except OSError:
                time.sleep(0.3)
        assert "textual.js" in page, "the web server did not answer with the Textual page"
        assert server.poll() is None
    finally:
        server.terminate()
        server.wait(timeout=10)
