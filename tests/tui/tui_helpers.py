"""Helpers of the TUI tests: an app with its history and data folder in tmp_path, waits for a condition
while the app runs, keys and clicks, the screen as text; the fixtures are re-exported by conftest.py."""

from __future__ import annotations

import asyncio
import functools
import time

import pytest
from textual import events
from textual.geometry import Offset

from crazyflie_sim.registration import register, registered
from groundstation.tui.app import GroundStationApp

SIZE = (120, 40)


def run_async(test):
    """Run an ``async def`` test in its own event loop (the project has no asyncio pytest plugin)."""

    @functools.wraps(test)
    def run(*args, **kwargs):
        return asyncio.run(test(*args, **kwargs))

    return run


@pytest.fixture
def make_app(tmp_path):
    def make(**kwargs) -> GroundStationApp:
        kwargs.setdefault("history_path", tmp_path / "config" / "uri-history.json")
        kwargs.setdefault("data_root", tmp_path / "data")
        kwargs.setdefault("uri", "sim://0")
        # the simulator as `groundstation tui` registers it (a test may have registered other options)
        kwargs.setdefault("simulator", registered() or register())
        return GroundStationApp(**kwargs)

    return make


async def wait_for(pilot, predicate, timeout_s: float = 10.0, step_s: float = 0.05) -> bool:
    """Let the app run until ``predicate()`` holds; False after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        await pilot.pause(step_s)
        await asyncio.sleep(0)
    return bool(predicate())


async def press(pilot, *keys: str) -> None:
    """Press keys without ``pilot.press``'s wait for an idle process (the in-process simulator keeps the
    process busy, so that wait always runs to its 1 s limit)."""
    for key in keys:
        character = " " if key == "space" else key if len(key) == 1 else None
        pilot.app.post_message(events.Key(key, character))
        await pilot.pause(0.05)


async def click(pilot, selector: str) -> None:
    pilot.app.query_one(selector).press()
    await pilot.pause(0.05)


async def mouse_click(pilot, selector: str, offset: tuple[int, int] = (1, 1)) -> None:
    """A mouse click on the widget ``selector`` (down, up, click at ``offset`` in it), as the terminal
    sends one, without ``pilot.click``'s waits for an idle process (see ``press``)."""
    app = pilot.app
    widget = app.screen.query_one(selector)
    x, y = widget.region.offset + offset
    arguments = dict(widget=widget, x=x, y=y, delta_x=0, delta_y=0, button=1, shift=False, meta=False)
    arguments.update(ctrl=False, screen_x=x, screen_y=y)
    app.mouse_position = Offset(x, y)
    for event in (
        events.MouseDown(**arguments),
        events.MouseUp(**arguments),
        events.Click(chain=1, **arguments),
    ):
        app.screen._forward_event(event)
        await pilot.pause(0.05)


async def type_into(pilot, selector: str, text: str) -> None:
    """Click into the text field ``selector``, clear it (home, ctrl+k) and type ``text``."""
    await mouse_click(pilot, selector)
    await press(pilot, "home", "ctrl+k")
    for character in text:
        pilot.app.post_message(events.Key(character, character))
    await pilot.pause(0.1)


async def choose(pilot, selector: str, value: str) -> None:
    """Pick ``value`` in the Select ``selector`` as a user does: click it open, arrow keys, enter."""
    select = pilot.app.query_one(selector)
    values = [option_value for _label, option_value in select._options]
    steps = values.index(value) - values.index(select.value)
    await mouse_click(pilot, selector, (2, 1))
    await press(pilot, *(["down"] * steps if steps > 0 else ["up"] * -steps), "enter")


def screen_text(app) -> str:
    """The current screen as plain text, one line per terminal row."""
    strips = app.screen._compositor.render_strips()
    return "\n".join("".join(segment.text for segment in strip).rstrip() for strip in strips)


def log_text(app) -> str:
    return "\n".join(text for _, text in app.query_one("#log-pane").entries)


def errors(app) -> list[str]:
    return [text for severity, text in app.query_one("#log-pane").entries if severity == "error"]


async def connect_sim(pilot, app, uri: str = "sim://0") -> None:
    await press(pilot, "f6")
    shown = await wait_for(pilot, lambda: app.telemetry is not None and app.sub_title == uri, 15)
    assert shown, log_text(app)
    assert await wait_for(pilot, lambda: app.status.samples > 10, 10), app.status


PATCHED_SIM_URI = "sim://7"


@pytest.fixture(scope="module")
def patched_sim_uri():
    """A simulated Crazyflie running the SNN firmware patch (no deck answering), served at sim://7 of the
    module's fleet (tests/conftest.py closes every fleet when a module ends)."""
    from crazyflie_sim.firmware.crazyflie import SimCrazyflie
    from crazyflie_sim.firmware.sim_config import SimConfig
    from crazyflie_sim.sim_time import RealtimeRunner

    fleet = (registered() or register()).fleet
    sim = SimCrazyflie(SimConfig(teensy_deck=True), seed=7)
    runner = RealtimeRunner(sim).start()
    fleet.attach(7, sim, runner)
    yield PATCHED_SIM_URI
    runner.stop()
