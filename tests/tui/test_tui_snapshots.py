"""Snapshot checks at a fixed terminal size (120 x 40): the screen as plain text, compared with the
files in snapshots/. After an intended layout change, regenerate them with
``UPDATE_TUI_SNAPSHOTS=1 .venv/bin/python -m pytest tests/tui/test_tui_snapshots.py`` and review the diff."""

from __future__ import annotations

import difflib
import os
from pathlib import Path

import pytest
from tui_helpers import SIZE, press, run_async, screen_text, wait_for

from groundstation.tui.help_screen import HelpScreen

SNAPSHOTS = Path(__file__).parent / "snapshots"


def check(name: str, text: str) -> None:
    path = SNAPSHOTS / f"{name}.txt"
    if os.environ.get("UPDATE_TUI_SNAPSHOTS") == "1":
        path.write_text(text + "\n", encoding="utf-8")
        return
    if not path.is_file():
        pytest.fail(f"{path} is missing; create it with UPDATE_TUI_SNAPSHOTS=1")
    expected = path.read_text(encoding="utf-8").rstrip("\n")
    if text != expected:
        diff = "\n".join(
            difflib.unified_diff(expected.splitlines(), text.splitlines(), "expected", "now", lineterm="")
        )
        pytest.fail(f"screen {name} changed:\n{diff}")


async def settled(pilot, app, marker: str) -> str:
    assert await wait_for(pilot, lambda: marker in screen_text(app))
    await pilot.wait_for_scheduled_animations()
    return screen_text(app)


@run_async
async def test_connect_screen(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        check("connect", await settled(pilot, app, "f1 Help"))


@run_async
async def test_flight_screen_before_connecting(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "6")
        check("flight", await settled(pilot, app, "Pre-flight checklist"))


@run_async
async def test_help_screen(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f1")
        assert await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen))
        check("help", await settled(pilot, app, "Keys"))
