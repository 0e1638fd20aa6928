"""Parameters (browse, search, set with the firmware's confirmation, refusals) and the console pane."""

from __future__ import annotations

import threading

from tui_helpers import SIZE, click, connect_sim, errors, log_text, press, run_async, screen_text, wait_for

from groundstation.app_services.params import ParamRow, filter_rows, parse_value
from groundstation.tui.messages import ConsoleText
from neurocf_common.errors import UserFacingError


def test_filter_and_parse_rules():
    rows = [
        ParamRow("pid_rate.roll_kp", "float", True, True, "250"),
        ParamRow("cpu.flash", "uint16_t", False, False, "1"),
    ]
    assert [r.name for r in filter_rows(rows, "RATE roll")] == ["pid_rate.roll_kp"]
    assert filter_rows(rows, "") == rows
    assert parse_value(rows[0], " 2.5 ") == 2.5
    assert parse_value(rows[1], "7") == 7
    for bad in ("seven", "1.5"):
        try:
            parse_value(rows[1], bad)
        except UserFacingError as exc:
            assert "cpu.flash" in str(exc)
        else:
            raise AssertionError(f"{bad!r} was accepted for a uint16_t")


@run_async
async def test_parameters_browse_search_set(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        await press(pilot, "7")
        pane = app.query_one("#parameters-pane")
        table = app.query_one("#param-table")
        assert table.row_count == len(pane.rows) > 50
        app.query_one("#param-search").value = "extpos stddev"
        assert await wait_for(pilot, lambda: table.row_count == 1)
        assert pane.selected().name == "locSrv.extPosStdDev"
        app.query_one("#param-value").value = "0.02"
        await click(pilot, "#param-set")
        assert await wait_for(pilot, lambda: "locSrv.extPosStdDev = 0.02" in log_text(app)), log_text(app)
        assert await wait_for(
            pilot, lambda: pane.selected() and abs(float(pane.selected().value) - 0.02) < 1e-6
        )
        assert abs(float(app.link.cf.param.get_value("locSrv.extPosStdDev")) - 0.02) < 1e-6
        app.query_one("#param-search").value = "cpu flash"
        assert await wait_for(pilot, lambda: table.row_count == 1)
        app.query_one("#param-value").value = "3"
        await click(pilot, "#param-set")
        assert await wait_for(pilot, lambda: errors(app))
        assert "read-only" in errors(app)[-1]
        await click(pilot, "#param-store")  # cpu.flash is not persistent either
        assert await wait_for(pilot, lambda: "not persistent" in errors(app)[-1])
        app.query_one("#param-search").value = "attitude roll_kp"
        assert await wait_for(pilot, lambda: table.row_count == 1)
        await click(pilot, "#param-store")
        assert await wait_for(pilot, lambda: "pid_attitude.roll_kp stored" in log_text(app)), log_text(app)
        assert "Traceback" not in screen_text(app)


@run_async
async def test_console_text_posted_from_a_cflib_thread_is_shown(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        thread = threading.Thread(
            target=lambda: [app.post_message(ConsoleText(t)) for t in ("SYS: boot\n", "DECK: ok\n")]
        )
        thread.start()
        thread.join()
        await press(pilot, "8")
        console = app.query_one("#console-pane")
        assert await wait_for(pilot, lambda: "DECK: ok" in console.text)
        assert console.text.index("SYS: boot") < console.text.index("DECK: ok")
        assert await wait_for(pilot, lambda: "SYS: boot" in screen_text(app))
