"""``groundstation tui --web`` in a real browser (Debian's headless Chromium, driven by selenium): the page
opened with its token connects with Enter alone and shows the dashboard; a second tab is told that another
tab holds the ground station; a reload starts a fresh session; and closing the tab in mid-flight lands the
simulated Crazyflie, which flies in a separate ``groundstation sim serve`` process so that its own log
says what happened (simulated time, height, vertical speed, motors).

The terminal's text is read from the page's xterm.js buffer. Skipped, with the reason, where chromium,
chromedriver or selenium is missing; CI installs them (.ci/run)."""

from __future__ import annotations

import pytest
from web_helpers import (
    chromium,
    click_text,
    open_tab,
    press,
    require_browser,
    sim_server,
    terminal_text,
    wait_for_text,
    wait_until,
    web_server,
)

pytestmark = pytest.mark.slow

HOVER_TAKEOFF_S, HOVER_HOLD_S = 2.0, 10.0  # groundstation/presets/sequences/hover.yaml
AIRBORNE_M = 0.3
GENTLE_DESCENT_MPS = 1.0  # a landing descends well below this; a drop from 0.3 m reaches 2.4 m/s
NEAR_GROUND_M = 0.2


@pytest.fixture(autouse=True)
def _browser():
    require_browser()


def test_enter_alone_connects_and_one_tab_holds_the_ground_station(tmp_path):
    from selenium.webdriver.common.keys import Keys

    with web_server(tmp_path) as server, chromium(tmp_path) as browser:
        browser.get(server.url)
        assert "token" not in browser.current_url  # redirected: the token lives in a cookie now
        start = wait_for_text(browser, "Crazyflie URI")
        assert "not connected" in start and "sim://0" in start  # the URI field holds the simulator
        press(browser, Keys.ENTER)  # nothing else: no click, no F6
        dashboard = wait_for_text(browser, "link connected sim://0")
        assert "battery" in dashboard and "rate setpoint vs gyro" in dashboard  # the Dashboard tab

        first = browser.current_window_handle
        open_tab(browser, server.url)
        refused = wait_for_text(browser, "open in another browser tab")
        assert "Crazyflie URI" not in refused  # no second ground station
        browser.close()
        browser.switch_to.window(first)
        assert "link connected sim://0" in terminal_text(browser)  # the first tab still holds it

        browser.refresh()  # a reload ends the session (nothing flies) and starts a new one
        fresh = wait_for_text(browser, "Crazyflie URI")
        wait_for_text(browser, "not connected")
        assert "link connected" not in fresh


def test_closing_the_tab_in_mid_flight_lands_the_crazyflie(tmp_path):
    from selenium.webdriver.common.keys import Keys

    with (
        sim_server(tmp_path) as sim,
        web_server(tmp_path, "--uri", sim.uri) as server,
        chromium(tmp_path) as browser,
    ):
        spare = browser.current_window_handle  # the browser lives on after the TUI's tab is closed
        open_tab(browser, server.url)
        wait_for_text(browser, f"link connected {sim.uri}")
        press(browser, "6")
        wait_for_text(browser, "flight area clear")
        click_text(browser, "flight area clear")
        wait_for_text(browser, "[x] flight area clear")
        press(browser, Keys.F9)  # hover: take off to 0.5 m in 2 s, hold 10 s, land

        airborne = wait_until(
            lambda: next((s for s in sim.states() if s["z_m"] > AIRBORNE_M), None), "the take-off"
        )
        lift_off = next(s for s in sim.states() if s["motors_on"])
        browser.close()  # the tab that flies goes away in mid-flight
        browser.switch_to.window(spare)
        closed_at = sim.states()[-1]
        assert closed_at["z_m"] > AIRBORNE_M and not closed_at["on_ground"]

        down = wait_until(
            lambda: next(
                (
                    s
                    for s in sim.states()
                    if s["t_s"] > closed_at["t_s"] and s["on_ground"] and not s["motors_on"]
                ),
                None,
            ),
            "the simulated Crazyflie on the ground with its motors off",
        )
        after = [s for s in sim.states() if closed_at["t_s"] <= s["t_s"] <= down["t_s"]]
        # landed, not dropped: a gentle descent, the motors stopped only near the ground
        assert min(s["vz_mps"] for s in after if s["z_m"] > NEAR_GROUND_M) > -GENTLE_DESCENT_MPS
        motors_off = next(s for s in after if not s["motors_on"])
        assert motors_off["z_m"] < NEAR_GROUND_M
        # and it landed because the tab went away, not because the sequence ended
        assert down["t_s"] < lift_off["t_s"] + HOVER_TAKEOFF_S + HOVER_HOLD_S
        assert airborne["t_s"] <= closed_at["t_s"]

        # the ground station exited once the Crazyflie was down; the server serves on
        wait_until(lambda: "ended: the ground station exited" in server.output(), "the session's end")
        assert server.process.poll() is None
