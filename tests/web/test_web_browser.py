"""``groundstation tui --web`` in a real browser (Debian's headless Chromium, driven by selenium): the page
opened with its token connects with Enter alone and shows the dashboard; a second tab is told that another
tab holds the ground station; a reload starts a fresh session; and the session going away in mid-flight
(the tab closed, the server stopped or killed) lands the simulated Crazyflie, which flies in a separate
``groundstation sim serve`` process so that its own log says what happened (simulated time, height,
vertical speed, motor commands).

The terminal's text is read from the page's xterm.js buffer. Skipped, with the reason, where chromium,
chromedriver or selenium is missing; CI installs them (.ci/run)."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from web_helpers import (
    HANG_GUARD_S,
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


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        found += [int(child) for child in (task / "children").read_text().split()]
    return found


def _exited(pid: int) -> bool:
    """Gone, or a zombie nobody reaps (its parent, the server, was killed)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "\nState:\tZ" in status


@pytest.mark.parametrize("going", ["tab closed", "server stopped", "server killed"])
def test_the_session_going_away_in_mid_flight_lands_the_crazyflie(tmp_path, going):
    """The tab closed, the server stopped (SIGTERM), or the server killed (SIGKILL): each lands."""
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
        (ground_station,) = _children(server.process.pid)
        if going == "tab closed":
            browser.close()
            browser.switch_to.window(spare)
        elif going == "server stopped":
            server.process.send_signal(signal.SIGTERM)
        else:
            server.process.send_signal(signal.SIGKILL)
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
        # and it landed because the session went away, not because the sequence ended
        assert down["t_s"] < lift_off["t_s"] + HOVER_TAKEOFF_S + HOVER_HOLD_S
        assert airborne["t_s"] <= closed_at["t_s"]

        # the ground station exited once the Crazyflie was down
        wait_until(lambda: _exited(ground_station), "the ground station's exit")
        if going == "tab closed":
            wait_until(lambda: "ended: the ground station exited" in server.output(), "the session's end")
            assert server.process.poll() is None  # the server serves on
        elif going == "server stopped":
            assert server.process.wait(timeout=HANG_GUARD_S) == 0
            said = server.output()
            assert "stopping: the ground station quits first" in said
            assert "ended: the ground station exited (code 0)" in said
