"""Smoke test of the real program in a real terminal: ``groundstation --sim-deck tui --uri sim://0`` (what
``make run`` starts) in a detached tmux session of 120 x 40, driven with ``send-keys`` and read with
``capture-pane``."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
GROUNDSTATION = Path(sys.executable).with_name("groundstation")

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")


SOCKET = f"tui-smoke-{uuid.uuid4().hex[:8]}"  # a tmux server of our own, not the user's
HANG_GUARD_S = 120.0  # how long a wait may last before the test is failed as hung (never a bound on speed)


def tmux(*args: str) -> str:
    return subprocess.run(["tmux", "-L", SOCKET, *args], capture_output=True, text=True, timeout=10).stdout


def wait_for_screen(session: str, text: str, hang_guard_s: float = HANG_GUARD_S) -> str:
    deadline = time.monotonic() + hang_guard_s
    screen = ""
    while time.monotonic() < deadline:
        screen = tmux("capture-pane", "-p", "-t", session)
        if text in screen:
            return screen
        time.sleep(0.2)
    raise AssertionError(f"{text!r} did not appear within {hang_guard_s} s; the screen was:\n{screen}")


def test_the_real_app_connects_to_the_simulator_and_quits(tmp_path):
    session = "smoke"
    command = (
        f"env XDG_CONFIG_HOME={tmp_path / 'config'} XDG_CACHE_HOME={tmp_path / 'cache'}"
        f" {GROUNDSTATION} --sim-deck tui --uri sim://0 --data {tmp_path / 'data'};"
        f" echo exit $? > {tmp_path / 'exit.txt'}"
    )
    subprocess.run(
        [
            "tmux",
            "-L",
            SOCKET,
            "-f",
            "/dev/null",
            "new-session",
            "-d",
            "-x",
            "120",
            "-y",
            "40",
            "-s",
            session,
        ],
        check=True,
        env={**os.environ, "TERM": "xterm-256color"},
        cwd=REPO_ROOT,
        timeout=10,
    )
    tmux("send-keys", "-t", session, command, "Enter")
    try:
        screen = wait_for_screen(session, "link connected sim://0")
        assert "rate setpoint vs gyro" in screen
        tmux("send-keys", "-t", session, "F1")
        screen = wait_for_screen(session, "Keys (also in the command palette")
        tmux("send-keys", "-t", session, "Escape")
        time.sleep(0.5)  # a key right after Escape would arrive as alt+key
        tmux("send-keys", "-t", session, "5")  # the Deck tab reaches the deck flying on sim://0
        screen = wait_for_screen(session, "the deck on the flying simulated Crazyflie sim://0")
        screen = wait_for_screen(session, "USB protocol")
        tmux("send-keys", "-t", session, "7")
        screen = wait_for_screen(session, "pid_attitude.roll_kp")
        assert "Traceback" not in screen
        tmux("send-keys", "-t", session, "C-q")
        deadline = time.monotonic() + HANG_GUARD_S
        while time.monotonic() < deadline and not (tmp_path / "exit.txt").is_file():
            time.sleep(0.2)
        assert (tmp_path / "exit.txt").read_text().strip() == "exit 0", "the app did not quit cleanly"
        # what the program left in the terminal once Textual gave it back (a traceback would be here)
        after = tmux("capture-pane", "-p", "-S", "-200", "-t", session)
        assert "Traceback" not in after and "Error" not in after, after
    finally:
        tmux("kill-server")
    assert (tmp_path / "config" / "neuro-crazyflie" / "uri-history.json").is_file()
