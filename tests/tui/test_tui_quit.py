"""Quitting (ctrl+q) mid-task: a recording is closed with what arrived (the dataset opens), a flight lands
before the app exits (a visible "landing…", a bounded wait), leaving the simulated Crazyflie on the ground
with its motors off, and a training is cancelled with the best model so far saved."""

from __future__ import annotations

import asyncio
import re
import time

from tui_helpers import (
    HANG_GUARD_S,
    SIZE,
    choose,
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
from training.data.dataset import open_dataset
from training.data.synthetic import write_synthetic_dataset
from training.models import resolve_model


async def exited(app, hang_guard_s: float = HANG_GUARD_S) -> bool:
    """Whether the app stopped running (polled without the pilot, which needs a running app)."""
    deadline = time.monotonic() + hang_guard_s
    while app.is_running and time.monotonic() < deadline:
        await asyncio.sleep(0.05)
    return not app.is_running


@run_async
async def test_quit_while_recording_leaves_a_readable_dataset(make_app, patched_sim_uri, tmp_path):
    app = make_app(uri=patched_sim_uri)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f6")
        assert await wait_for(pilot, lambda: app.status.samples > 10), log_text(app)
        await press(pilot, "3")
        await choose(pilot, "#record-preset", "training")
        await press(pilot, "f8")
        counters = app.query_one("#record-counters")
        shown = re.compile(r"(\d+) samples,")
        assert await wait_for(pilot, lambda: int((shown.search(str(counters.render())) or [0, 0])[1]) > 500)
        samples_at_quit = int(shown.search(str(counters.render()))[1])
        await press(pilot, "ctrl+q")
        assert await exited(app), log_text(app)
        assert not errors(app), errors(app)
    (path,) = (tmp_path / "data" / "datasets").iterdir()
    dataset = open_dataset(path)
    assert dataset.source_kind == "appchannel" and dataset.n_samples >= samples_at_quit
    assert dataset.manifest["ended"]["reason"] == "stopped"


@run_async
async def test_quit_while_flying_lands_first(make_app):
    uri = "sim://5"  # a Crazyflie of its own, fresh on the ground
    sim = (registered() or register()).fleet.sim(parse_sim_uri(uri))
    app = make_app(uri=uri)
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app, uri)
        assert await wait_for(pilot, lambda: app.status.battery_v is not None)
        await press(pilot, "6")
        flight, log = app.query_one("#flight-pane"), app.query_one("#log-pane")
        app.query_one("#area-clear").value = True
        await press(pilot, "f9")  # hover: 2 s up, 10 s holding, then its own landing
        assert await wait_for(pilot, lambda: sim.true_state().position[2] > 0.3), log_text(app)
        await press(pilot, "ctrl+q")
        assert await wait_for(pilot, lambda: "landing…" in screen_text(app)), screen_text(app)
        assert app.is_running and not sim.true_state().on_ground  # it waits for the landing
        assert await exited(app), log_text(app)
    state = sim.true_state()
    assert state.on_ground and state.position[2] < 0.05, state
    assert [sim.motor_ratio(k) for k in range(4)] == [0, 0, 0, 0], "the motors still run"
    trace = flight.traces[0]
    assert trace.failed and "abort" in trace.failure
    assert landed_early(trace), trace.commands  # the quit's landing, not the sequence's
    assert "Traceback" not in "\n".join(text for _, text in log.entries)


@run_async
async def test_quit_while_training_keeps_the_best_model(make_app, tmp_path):
    write_synthetic_dataset(tmp_path / "data" / "datasets", seed=3, n_flights=3, duration_s=9.0)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "4")
        await choose(pilot, "#train-preset", "tiny")
        app.query_one("#train-epochs").value = "500"
        await click(pilot, "#train-start")
        pane = app.query_one("#training-pane")
        assert await wait_for(pilot, lambda: len(pane.step_losses) >= 3), log_text(app)
        await press(pilot, "ctrl+q")
        assert await exited(app), log_text(app)
    assert len(pane.step_losses) < 500 * 3  # cancelled, not run to the end
    assert resolve_model(str(tmp_path / "data" / "models" / "model")).kind == "snn"
