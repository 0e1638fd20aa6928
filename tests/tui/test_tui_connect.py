"""Connect and dashboard against the simulated Crazyflie (sim://0): live data arrives, the plots redraw
from the ring buffer at a bounded rate, and failures are messages, not tracebacks."""

from __future__ import annotations

import json
import socket

import pytest
from tui_helpers import SIZE, connect_sim, errors, log_text, press, run_async, screen_text, wait_for


@run_async
async def test_connect_to_the_simulator_shows_live_data(make_app, tmp_path):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        assert app.query_one("#tabs").active == "dashboard"
        samples_before = app.status.samples
        assert await wait_for(pilot, lambda: app.status.samples > samples_before + 20)
        assert await wait_for(pilot, lambda: app.status.battery_v is not None)
        text = screen_text(app)
        assert "link connected sim://0" in text
        assert "battery 4." in text and "controller PID" in text
        assert "rate setpoint vs gyro (deg/s): roll" in text
        assert app.query_one("#plot-rates").series_count == 2  # setpoint and gyro
        assert app.query_one("#plot-pid").series_count == 3  # the stock rate PID's P, I, D
        assert not errors(app), errors(app)
        await press(pilot, "f7")
        assert await wait_for(pilot, lambda: app.link is None)
        assert "disconnected from sim://0" in log_text(app)
    history = json.loads((tmp_path / "config" / "uri-history.json").read_text())
    assert history[0] == "sim://0"


@run_async
async def test_plots_redraw_at_a_bounded_rate_not_per_sample(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        dashboard = app.query_one("#dashboard-pane")
        redraws, samples = dashboard.redraws, app.status.samples
        assert await wait_for(pilot, lambda: dashboard.redraws >= redraws + 10), "the plots did not update"
        new_redraws, new_samples = dashboard.redraws - redraws, app.status.samples - samples
        assert new_samples > new_redraws  # 50 Hz of samples, at most REDRAW_HZ of drawing
        drawn_at = list(dashboard.limit.drawn_at)
        gaps = [later - earlier for earlier, later in zip(drawn_at, drawn_at[1:], strict=False)]
        assert min(gaps) >= dashboard.limit.period_s - 1e-3, gaps  # however fast the updates came
        await press(pilot, "1")  # away from the dashboard: the plots are left alone
        hidden_at = dashboard.redraws
        assert await wait_for(pilot, lambda: app.status.samples > new_samples + samples + 20)
        assert dashboard.redraws == hidden_at
        await press(pilot, "2")  # and back: drawn again at once
        assert await wait_for(pilot, lambda: dashboard.redraws > hidden_at)


@run_async
async def test_axis_keys_switch_the_plotted_axis(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        await press(pilot, "p")
        assert await wait_for(pilot, lambda: "pitch" in app.query_one("#plot-rates").title)
        await press(pilot, "y")
        assert await wait_for(pilot, lambda: "yaw" in app.query_one("#plot-pid").title)
        assert await wait_for(pilot, lambda: "rate controller terms: yaw" in screen_text(app))


@pytest.fixture
def silent_uri():
    """A UDP URI whose port is open but never answers (a Crazyflie that is off, as the link sees it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        peer.bind(("127.0.0.1", 0))
        yield f"udp://127.0.0.1:{peer.getsockname()[1]}"


@run_async
async def test_a_silent_uri_fails_with_a_message_after_the_timeout(make_app, silent_uri):
    app = make_app(uri=silent_uri, timeout_s=1.0)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f6")
        assert await wait_for(pilot, lambda: errors(app)), log_text(app)
        assert app.link is None
        assert errors(app)[0].startswith(f"{silent_uri}: no answer from {silent_uri} within 1 s"), errors(app)
        status = str(app.query_one("#connect-status").render())
        assert status.startswith(f"not connected: no answer from {silent_uri}"), status
        assert not app.query_one("#connect-busy").display
        assert app.query_one("#tabs").active == "connect"
        assert "Traceback" not in screen_text(app)


@run_async
async def test_disconnect_while_connecting_gives_up(make_app, silent_uri):
    app = make_app(uri=silent_uri, timeout_s=5.0)  # long enough for the keys below to come first
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f6", "f6")  # a second connect while the first is under way is refused
        assert await wait_for(pilot, lambda: f"already connecting to {silent_uri}" in log_text(app))
        await press(pilot, "f7")
        assert await wait_for(pilot, lambda: f"gave up connecting to {silent_uri}" in log_text(app))
        assert await wait_for(pilot, lambda: not [w for w in app.workers if w.group == "link"])
        await pilot.pause(0)  # the messages the finished worker posted have been handled
        assert app.link is None and not errors(app), log_text(app)  # its failure no longer matters
        assert str(app.query_one("#connect-status").render()) == "not connected"


@run_async
async def test_a_malformed_uri_is_reported(make_app):
    app = make_app(uri="sim://zero")
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f6")
        assert await wait_for(pilot, lambda: errors(app))
        assert "sim://N" in " ".join(errors(app)) or "sim://zero" in " ".join(errors(app))
        assert app.link is None
        assert "Traceback" not in screen_text(app)


@run_async
async def test_scan_lists_the_simulator_and_offers_it(make_app):
    app = make_app(uri="")
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f5")
        assert await wait_for(pilot, lambda: "found" in str(app.query_one("#connect-status").render()))
        found = app.query_one("#found")
        assert "sim://0" in [str(found.get_option_at_index(i).prompt) for i in range(found.option_count)]
        assert app.query_one("#uri").value == "sim://0"  # no radio here: the simulator is the default


def sim_faults(index: int = 0):
    import cflib.crtp

    from crazyflie_sim.crtp.sim_driver import SimDriver

    driver = next(c for c in reversed(cflib.crtp.CLASSES) if isinstance(c, type) and issubclass(c, SimDriver))
    return driver.fleet.faults(index)


@run_async
async def test_a_lost_link_is_reported_and_the_app_stays_up(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        faults = sim_faults()
        faults.drop_link()
        try:
            assert await wait_for(pilot, lambda: app.link is None), log_text(app)
            assert any("sim://0" in e for e in errors(app)), log_text(app)
            assert "not connected" in str(app.query_one("#connect-status").render())
        finally:
            faults.reconnect()
        await press(pilot, "f6")  # and the next connection works again
        assert await wait_for(pilot, lambda: app.telemetry is not None and app.status.samples > 5)
        assert "Traceback" not in screen_text(app)
