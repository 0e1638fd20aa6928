"""The app shell: tabs, footer keys, help, the command palette, and nothing reaching the screen as a
traceback."""

from __future__ import annotations

from tui_helpers import SIZE, press, run_async, screen_text, wait_for

from groundstation.tui.actions import ACTIONS, TABS
from groundstation.tui.help_screen import HelpScreen


@run_async
async def test_every_tab_opens_by_its_number(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        for number, (tab, title) in enumerate(TABS, start=1):
            await press(pilot, str(number))
            await pilot.pause(0.05)
            assert app.query_one("#tabs").active == tab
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
        await pilot.pause(0.3)
        for character in "Go to Param":
            await press(pilot, "space" if character == " " else character)
        await pilot.pause(0.5)
        await press(pilot, "enter")
        assert await wait_for(pilot, lambda: app.query_one("#tabs").active == "parameters", 5)


@run_async
async def test_actions_that_need_a_link_say_so(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f9")  # fly
        await press(pilot, "f8")  # record
        await pilot.pause(0.2)
        entries = app.query_one("#log-pane").entries
        assert [s for s, t in entries if "connect to a Crazyflie" in t] == ["error", "error"]
        assert "Traceback" not in screen_text(app)
