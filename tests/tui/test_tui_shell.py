"""The app shell: tabs, footer keys, help, the command palette, and nothing reaching the screen as a
traceback."""

from __future__ import annotations

import threading

from textual.command import CommandPalette
from tui_helpers import SIZE, errors, log_text, press, run_async, screen_text, wait_for

from groundstation.tui.actions import ACTIONS, TABS
from groundstation.tui.help_screen import HelpScreen
from groundstation.tui.messages import Report
from groundstation.tui.panes.connect import ConnectPane
from neurocf_common.errors import UserFacingError


@run_async
async def test_every_tab_opens_by_its_number(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        for number, (tab, title) in enumerate(TABS, start=1):
            await press(pilot, str(number))
            assert await wait_for(pilot, lambda tab=tab: app.query_one("#tabs").active == tab)
            assert title in screen_text(app)
        assert "Traceback" not in screen_text(app)


@run_async
async def test_footer_shows_the_main_keys(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        assert await wait_for(pilot, lambda: "f1 Help" in screen_text(app))
        footer = screen_text(app).splitlines()[-1]
        for key, title in (("f1", "Help"), ("f6", "Connect"), ("f9", "Fly")):
            assert f"{key} {title}" in footer, footer
        assert "ABORT" not in footer  # the abort key is active (and shown) only while flying


@run_async
async def test_help_lists_every_action_and_closes(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f1")
        assert await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen))
        assert await wait_for(pilot, lambda: "Keys" in screen_text(app))
        text = screen_text(app)
        for action in ACTIONS[:8]:
            assert action.title in text
        await press(pilot, "escape")
        assert await wait_for(pilot, lambda: not isinstance(app.screen, HelpScreen))


@run_async
async def test_command_palette_offers_the_actions(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        titles = [command.title for command in app.get_system_commands(app.screen)]
        for action in ACTIONS:
            if action.action not in ("command_palette", "quit"):
                assert any(t.startswith(action.title) for t in titles), action.title
        await press(pilot, "ctrl+p")
        assert await wait_for(pilot, lambda: isinstance(app.screen, CommandPalette))
        for character in "Go to Param":
            await press(pilot, "space" if character == " " else character)
        assert await wait_for(pilot, lambda: "Go to Parameters" in screen_text(app))
        await press(pilot, "enter")
        assert await wait_for(pilot, lambda: app.query_one("#tabs").active == "parameters")


@run_async
async def test_actions_that_need_a_link_say_so(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f9")  # fly
        await press(pilot, "f8")  # record
        entries = app.query_one("#log-pane").entries
        assert await wait_for(
            pilot, lambda: len([t for s, t in entries if "connect to a Crazyflie" in t]) == 2
        )
        assert [s for s, t in entries if "connect to a Crazyflie" in t] == ["error", "error"]
        assert "Traceback" not in screen_text(app)


@run_async
async def test_reports_arriving_under_a_modal_screen_reach_the_log(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f1")
        assert await wait_for(pilot, lambda: isinstance(app.screen, HelpScreen))
        worker = threading.Thread(
            target=lambda: app.post_message(Report("deck: lost while reading", "error"))
        )
        worker.start()
        worker.join()
        assert await wait_for(pilot, lambda: "deck: lost while reading" in log_text(app))
        assert isinstance(app.screen, HelpScreen)  # it arrived with the help still open


def _refuse() -> None:
    raise UserFacingError("the file is not a model")


def _crash() -> None:
    raise ZeroDivisionError("division by zero")


@run_async
async def test_a_worker_failure_is_one_line_and_a_bug_says_so(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        pane = app.query_one(ConnectPane)
        pane.run_worker(_refuse, name="probe", thread=True, exit_on_error=False)
        assert await wait_for(pilot, lambda: errors(app))
        assert errors(app) == ["probe: the file is not a model"] and app.bugs == []
        pane.run_worker(_crash, name="probe", thread=True, exit_on_error=False)
        assert await wait_for(pilot, lambda: len(errors(app)) == 2)
        assert errors(app)[1] == (
            "probe failed (a bug; its traceback is in the Log tab): ZeroDivisionError: division by zero"
        )
        assert app.bugs == errors(app)[1:]
        log = app.query_one("#app-log")
        assert await wait_for(pilot, lambda: any("in _crash" in str(line) for line in log.lines))
        assert app.is_running and "Traceback" not in screen_text(app)
        app.bugs.clear()  # seen: the make_app fixture fails a test that leaves a bug behind
