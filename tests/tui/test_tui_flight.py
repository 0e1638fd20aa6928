"""Flight tests on sim://0: the checklist gates the start, a short step sequence flies with the PID and
fills the results table and the report figure, and the abort key lands a run at once."""

from __future__ import annotations

import re

from tui_helpers import (
    SIZE,
    click,
    connect_sim,
    errors,
    landed_early,
    log_text,
    press,
    run_async,
    screen_text,
    wait_for,
)

from crazyflie_sim.crtp.sim_driver import parse_sim_uri
from crazyflie_sim.registration import register, registered
from groundstation.app_services.live import LinkStatus
from groundstation.app_services.preflight import checklist, ready
from groundstation.flight.sequence import load_sequence

SHORT_STEP = """\
name: short-step
controller: pid
position_source: onboard
steps:
  - {takeoff: {height: 0.5, duration: 1.5}}
  - {hold: 1.0}
  - {go_to: {x: 0.3, y: 0.0, z: 0.5, duration: 1.5}, measure: true}
  - {hold: 2.5}
  - {land: {duration: 1.5}}
"""


def test_checklist_rules():
    sequence = load_sequence("hover")
    good = LinkStatus(uri="sim://0", state="connected", battery_v=4.0, flight_state="on ground")
    assert ready(checklist(good, sequence, "pid", False, area_clear=True))
    assert not ready(checklist(good, sequence, "pid", False, area_clear=False))
    assert not ready(checklist(good, sequence, "snn", False, area_clear=True))  # unpatched firmware
    low = LinkStatus(uri="sim://0", state="connected", battery_v=3.5, flight_state="on ground")
    assert not ready(checklist(low, sequence, "pid", False, area_clear=True))
    flying = LinkStatus(uri="sim://0", state="connected", battery_v=4.0, flight_state="flying")
    assert not ready(checklist(flying, sequence, "pid", False, area_clear=True))


@run_async
async def test_fly_a_step_with_the_pid_and_see_the_results(make_app, tmp_path):
    sequence_file = tmp_path / "short-step.yaml"
    sequence_file.write_text(SHORT_STEP)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        assert await wait_for(pilot, lambda: app.status.battery_v is not None)
        await press(pilot, "6")
        app.query_one("#sequence-file").value = str(sequence_file)
        await click(pilot, "#fly-button")
        assert await wait_for(pilot, lambda: errors(app))
        assert errors(app)[-1].endswith("checklist is not complete: flight area clear (operator)")
        app.query_one("#area-clear").value = True
        await press(pilot, "f9")
        assert await wait_for(pilot, lambda: app.flight_active.is_set())
        assert await wait_for(pilot, lambda: "space ABORT" in screen_text(app))  # shown while flying
        plot = app.query_one("#plot-position")
        assert await wait_for(pilot, lambda: plot.series_count >= 2)
        assert await wait_for(pilot, lambda: "flight test finished" in log_text(app)), log_text(app)
        results = str(app.query_one("#flight-results").render())
        pane = app.query_one("#flight-pane")
        assert not pane.traces[0].failed, (pane.traces[0].failure, log_text(app))
        assert "PID" in results and re.search(r"runs measured\s+1 of 1", results), results
        assert "x overshoot (mm)" in results
        pane = app.query_one("#flight-pane")
        assert pane.plot_path is not None and pane.plot_path.is_file()
        assert str(pane.plot_path) in results
        assert not pane.traces[0].failed
        assert not app.flight_active.is_set()


@run_async
async def test_abort_lands_at_once(make_app, tmp_path):
    # A Crazyflie of its own: the previous test's landing may leave sim://0's supervisor locked.
    uri = "sim://4"
    sim = (registered() or register()).fleet.sim(parse_sim_uri(uri))
    app = make_app(uri=uri)
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app, uri)
        assert await wait_for(pilot, lambda: app.status.battery_v is not None)
        await press(pilot, "6")
        app.query_one("#area-clear").value = True
        await press(pilot, "f9")  # hover: 2 s up, 10 s holding, then its own landing
        assert await wait_for(pilot, lambda: sim.true_state().position[2] > 0.3), log_text(app)
        app.query_one("#runs").focus()  # escape aborts even with the focus in a text field
        await press(pilot, "escape")
        assert await wait_for(pilot, lambda: "flight test finished" in log_text(app)), log_text(app)
        trace = app.query_one("#flight-pane").traces[0]
        assert trace.failed and "abort" in trace.failure
        assert landed_early(trace), trace.commands
        state = sim.true_state()
        assert state.on_ground and state.position[2] < 0.05, state
        assert "ABORT: landing now" in log_text(app)


@run_async
async def test_space_aborts_while_flying_and_is_a_normal_key_otherwise(make_app):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "6")
        app.query_one("#runs").focus()
        await press(pilot, "space")
        runs = app.query_one("#runs")
        assert await wait_for(
            pilot, lambda: runs.value.endswith(" ")
        )  # no flight: space types into the field
        assert "abort" not in log_text(app)
        app.flight_active.set()  # as FlightPane.start does, with the focus released
        app.set_focus(None)
        await press(pilot, "space")
        assert await wait_for(
            pilot, lambda: "abort: no flight is running" in log_text(app)
        )  # the binding took it
        assert runs.value.endswith(" ") and not runs.value.endswith("  ")
