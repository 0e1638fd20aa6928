"""Helpers of the TUI tests: an app with its history and data folder in tmp_path, waits for a condition
while the app runs, keys and clicks, the screen as text; the fixtures are re-exported by conftest.py.

Keys and clicks go in as the terminal driver sends them: ``events.Key``, ``events.MouseDown`` and
``events.MouseUp`` posted to the app (which makes the ``Click`` itself), not through ``Pilot.press`` and
``Pilot.click``, which wait for the process to go idle after each event: the in-process simulator never
lets it, so each wait would run to its 1 s limit. Waiting is ``wait_for``: a condition, with a hang guard
only (``HANG_GUARD_S``), never a bound on how long the app may take."""

from __future__ import annotations

import asyncio
import functools
import time

import pytest
from textual import events
from textual.widgets import OptionList, Select

from crazyflie_sim.registration import register, registered
from groundstation.flight.sequence import load_sequence
from groundstation.tui.app import GroundStationApp

SIZE = (120, 40)
HANG_GUARD_S = 120.0  # how long a wait may last before the test is failed as hung


def run_async(test):
    """Run an ``async def`` test in its own event loop (the project has no asyncio pytest plugin)."""

    @functools.wraps(test)
    def run(*args, **kwargs):
        return asyncio.run(test(*args, **kwargs))

    return run


@pytest.fixture
def make_app(tmp_path):
    """Makes apps with their files in tmp_path; the test fails if a worker of any of them failed with a
    bug (an exception other than UserFacingError: ``app.bugs``), even when the test did not look."""
    apps: list[GroundStationApp] = []

    def make(**kwargs) -> GroundStationApp:
        kwargs.setdefault("history_path", tmp_path / "config" / "uri-history.json")
        kwargs.setdefault("data_root", tmp_path / "data")
        kwargs.setdefault("uri", "sim://0")
        # the simulator as `groundstation tui` registers it (a test may have registered other options)
        kwargs.setdefault("simulator", registered() or register())
        apps.append(GroundStationApp(**kwargs))
        return apps[-1]

    yield make
    bugs = [bug for app in apps for bug in app.bugs]
    assert not bugs, f"a worker failed with a bug: {bugs}"


async def wait_for(pilot, predicate, hang_guard_s: float = HANG_GUARD_S, step_s: float = 0.05) -> bool:
    """Let the app run until ``predicate()`` holds; False if it still does not after ``hang_guard_s``."""
    deadline = time.monotonic() + hang_guard_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        await pilot.pause(step_s)
    return bool(predicate())


async def press(pilot, *keys: str) -> None:
    """Press keys as the terminal does (see the module docstring)."""
    for key in keys:
        character = " " if key == "space" else key if len(key) == 1 else None
        pilot.app.post_message(events.Key(key, character))
        await pilot.pause(0.05)


async def click(pilot, selector: str) -> None:
    pilot.app.query_one(selector).press()
    await pilot.pause(0.05)


async def mouse_click(pilot, selector: str, offset: tuple[int, int] = (1, 1)) -> None:
    """A mouse click on the widget ``selector`` at ``offset`` in it, as the terminal sends one: button
    down and up at the same cell (the app turns them into a ``Click``)."""
    app = pilot.app
    widget = app.screen.query_one(selector)
    # where the user sees it: a tab switched to just now may not have been laid out yet
    assert await wait_for(pilot, lambda: widget.is_on_screen and widget.region.area > 0), selector
    x, y = widget.region.offset + offset
    arguments = dict(widget=None, x=x, y=y, delta_x=0, delta_y=0, button=1, shift=False, meta=False)
    arguments.update(ctrl=False, screen_x=x, screen_y=y)
    for event in (events.MouseDown(**arguments), events.MouseUp(**arguments)):
        app.post_message(event)
        await pilot.pause(0.05)


async def type_into(pilot, selector: str, text: str) -> None:
    """Click into the text field ``selector``, clear it (home, ctrl+k) and type ``text``."""
    await mouse_click(pilot, selector)
    await press(pilot, "home", "ctrl+k")
    for character in text:
        pilot.app.post_message(events.Key(character, character))
    await pilot.pause(0.1)


async def choose(pilot, selector: str, label: str) -> None:
    """Pick the option shown as ``label`` in the Select ``selector`` as a user does: click it open, arrow
    keys to it from the highlighted (current) one, enter."""
    select = pilot.app.query_one(selector, Select)
    await mouse_click(pilot, selector, (2, 1))
    options = select.query_one(OptionList)
    assert await wait_for(pilot, lambda: select.expanded and options.highlighted is not None)
    labels = [str(options.get_option_at_index(i).prompt) for i in range(options.option_count)]
    steps = labels.index(label) - options.highlighted
    await press(pilot, *(["down"] * steps if steps > 0 else ["up"] * -steps), "enter")
    assert await wait_for(pilot, lambda: not select.expanded)


def screen_text(app) -> str:
    """The current screen as plain text, one line per terminal row. Textual has no public text dump (its
    ``export_screenshot`` is SVG), so this reads the screen's compositor, as that export does."""
    strips = app.screen._compositor.render_strips()
    return "\n".join("".join(segment.text for segment in strip).rstrip() for strip in strips)


def log_text(app) -> str:
    return "\n".join(text for _, text in app.query_one("#log-pane").entries)


def errors(app) -> list[str]:
    return [text for severity, text in app.query_one("#log-pane").entries if severity == "error"]


async def connect_sim(pilot, app, uri: str = "sim://0") -> None:
    await press(pilot, "f6")
    shown = await wait_for(pilot, lambda: app.telemetry is not None and app.sub_title == uri)
    assert shown, log_text(app)
    assert await wait_for(pilot, lambda: app.status.samples > 10), app.status


def landed_early(trace, sequence_name: str = "hover") -> bool:
    """Whether the run ended with a landing (then the motors stopped) that began before the sequence's own
    landing was due: an abort's, not the sequence's. Times are the run's own (since its start)."""
    sequence = load_sequence(sequence_name)
    own_landing_s = sum(step.duration_s for step in sequence.steps[:-1])
    *_, land, stop = trace.commands
    return (land.kind, stop.kind) == ("land", "stop") and land.time_s < own_landing_s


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
