"""A newcomer's first session, from the TUI alone with keys and clicks (docs/tui.md "A first session"),
on the fleet ``groundstation --sim-deck tui`` flies: simulated Crazyflies with the SNN firmware patch and
the real deck firmware (deck_sim) in the loop.

Record a training-grade dataset (F8) while the PID flies hover (F9), another while it flies the paper's
step; train on both (preset ``quick``, one epoch: the deck's compiled shape) with the progress bar; export;
upload to the flying deck from the Deck tab (its port is ``sim://0``); fly the paper's step with the SNN,
then with the PID again; the results table shows SNN beside PID. Figures are printed, not asserted
tightly: a one-epoch model is judged on completing its flight with the SNN in control.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from tui_helpers import (
    SIZE,
    choose,
    connect_sim,
    errors,
    log_text,
    mouse_click,
    press,
    run_async,
    screen_text,
    type_into,
    wait_for,
)

from crazyflie_sim.registration import SimOptions, register, unregister
from groundstation.tui.confirm import ConfirmScreen
from training.data.dataset import open_dataset
from training.data.flight import require_training_grade
from training.models import resolve_model

pytestmark = pytest.mark.slow

SNN_ROLL_PITCH = 0b011  # snn_link.active: bit 0 roll, bit 1 pitch


@pytest.fixture
def sim_deck_fleet():
    """``--sim-deck`` for this test: sim:// reaches a fresh fleet of deck-carrying Crazyflies (registered
    as the CLI registers it; another test's fleet is closed first, so its real-time simulators cannot
    starve this flight's telemetry), closed afterwards."""
    unregister()
    try:
        yield register(SimOptions(deck=True))
    finally:
        unregister()


def finished_flights(app) -> int:
    return log_text(app).count("flight test finished")


def recordings(app) -> list[str]:
    return [
        line.split("recording written to ", 1)[1]
        for line in log_text(app).splitlines()
        if "written to" in line
    ]


async def checklist_complete(pilot, app) -> None:
    """Wait, as the user does, until every line of the pre-flight checklist is ticked (after a landing
    the Crazyflie counts as flying for a moment)."""
    checklist = app.query_one("#checklist")
    assert await wait_for(pilot, lambda: "[ ]" not in str(checklist.render())), checklist.render()


async def record_while_flying(pilot, app, sequence: str) -> None:
    """F8 (record, training preset), F9 (fly ``sequence`` with the PID), then F8 once it has landed."""
    flights, recorded = finished_flights(app), len(recordings(app))
    await press(pilot, "f8")
    counters = app.query_one("#record-counters")
    assert await wait_for(pilot, lambda: " samples," in str(counters.render())), log_text(app)
    await press(pilot, "6")
    await choose(pilot, "#sequence", sequence)
    await checklist_complete(pilot, app)
    await press(pilot, "f9")
    assert await wait_for(pilot, lambda: finished_flights(app) > flights), log_text(app)
    await press(pilot, "f8")
    assert await wait_for(pilot, lambda: len(recordings(app)) > recorded), log_text(app)
    trace = app.query_one("#flight-pane").traces[-1]
    assert not trace.failed, (trace.failure, log_text(app))


@run_async
async def test_a_first_session_record_train_upload_fly(make_app, sim_deck_fleet, tmp_path, capsys):
    timings: dict[str, float] = {}
    app = make_app(uri="sim://0")
    async with app.run_test(size=SIZE) as pilot:
        t = time.monotonic()
        await connect_sim(pilot, app)  # F6
        await press(pilot, "5")  # the Deck tab offers the deck flying on sim://0
        status = app.query_one("#deck-status")
        assert await wait_for(pilot, lambda: "USB protocol" in str(status.render()) or errors(app))
        assert app.query_one("#deck-port").value == "sim://0", log_text(app)
        assert "flying simulated Crazyflie sim://0" in screen_text(app)
        crc_before = str(status.render()).split("CRC ")[1].split()[0]
        timings["connect"] = time.monotonic() - t

        # 1. two training-grade recordings, each while the PID flies (hover, then the paper's step)
        t = time.monotonic()
        await press(pilot, "3")
        await choose(pilot, "#record-preset", "training")
        await press(pilot, "6")
        await mouse_click(pilot, "#area-clear")
        assert app.query_one("#area-clear").value
        await press(pilot, "3")
        await record_while_flying(pilot, app, "hover")
        await record_while_flying(pilot, app, "paper-step")
        timings["record and fly PID"] = time.monotonic() - t
        assert not errors(app), errors(app)
        for path in recordings(app):
            dataset = open_dataset(path)
            require_training_grade(dataset)
            assert dataset.source_kind == "appchannel" and dataset.n_samples > 500 * 10
            assert dataset.columns()["armed"].any(), f"{path}: no thrust in the recording"
        assert "runs measured" in str(app.query_one("#flight-results").render())

        # 2. train on them (the Training tab's datasets folder holds both), with the progress bar
        t = time.monotonic()
        await press(pilot, "4")
        await choose(pilot, "#train-preset", "quick")
        await type_into(pilot, "#train-epochs", "1")
        await mouse_click(pilot, "#train-start")
        pane, bar = app.query_one("#training-pane"), app.query_one("#train-progress")
        assert await wait_for(pilot, lambda: 0 < (bar.percentage or 0) < 1 or errors(app)), log_text(app)
        assert "ETA" in screen_text(app)
        assert await wait_for(pilot, lambda: pane.outcome is not None or errors(app)), log_text(app)
        assert not errors(app), errors(app)
        assert bar.percentage == 1.0 and not pane.outcome.cancelled
        timings["train"] = time.monotonic() - t
        await mouse_click(pilot, "#train-export")
        assert await wait_for(pilot, lambda: "wrote " in log_text(app)), log_text(app)
        blob = tmp_path / "data" / "models" / "model.snnw"
        assert resolve_model(str(blob)).kind == "snn"

        # 3. upload it to the flying deck: the Deck tab's weights field holds the exported blob
        t = time.monotonic()
        await press(pilot, "5")
        assert app.query_one("#deck-weights").value == str(blob)
        await mouse_click(pilot, "#deck-upload-button")
        assert await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await press(pilot, "y")
        assert await wait_for(pilot, lambda: "verified" in log_text(app) or errors(app)), log_text(app)
        assert not errors(app), errors(app)
        crc = int.from_bytes(blob.read_bytes()[-4:], "little")
        assert await wait_for(pilot, lambda: f"CRC 0x{crc:08X}" in str(status.render()))
        assert f"0x{crc:08X}" != crc_before
        timings["upload"] = time.monotonic() - t

        # 4. the paper's step with the SNN; the results table holds SNN beside PID
        t = time.monotonic()
        await press(pilot, "6")
        await choose(pilot, "#controller", "SNN")
        await checklist_complete(pilot, app)
        await press(pilot, "f9")
        assert await wait_for(pilot, lambda: finished_flights(app) == 3), log_text(app)
        timings["fly SNN"] = time.monotonic() - t
        flight = app.query_one("#flight-pane")
        snn = flight.traces[-1]
        assert snn.controller == "snn" and not snn.failed, (snn.failure, log_text(app))
        airborne = np.nan_to_num(snn.column("z"), nan=0.0) > 0.5
        active = snn.column("snn_link.active")[airborne].astype(int)
        snn_share = float(np.mean((active & SNN_ROLL_PITCH) == SNN_ROLL_PITCH))
        # Most of the flight, not all: on a loaded machine the real-time deck_sim misses a reply now and
        # then, and the patch flies those steps on the PID (snn_link.status not 1 "OK"; measured 93-98 %).
        link_status = np.unique(snn.column("snn_link.status")[airborne], return_counts=True)
        assert snn_share > 0.8, (
            f"the SNN drove roll and pitch in only {snn_share:.1%} of the airborne samples;"
            f" snn_link.status values and counts {link_status}"
        )

        # 5. and the PID again on the same Crazyflie: the switch back to the stock controller
        t = time.monotonic()
        await choose(pilot, "#controller", "PID")
        await checklist_complete(pilot, app)
        await press(pilot, "f9")
        assert await wait_for(pilot, lambda: finished_flights(app) == 4), log_text(app)
        timings["fly PID"] = time.monotonic() - t
        pid = flight.traces[-1]
        assert pid.controller == "pid" and not pid.failed, (pid.failure, log_text(app))
        assert not np.any(pid.column("snn_link.active")[np.nan_to_num(pid.column("z")) > 0.5])
        results = str(app.query_one("#flight-results").render())
        assert "SNN" in results and "PID" in results and "x rise time" in results, results
        assert re.search(r"runs measured\s+1 of 1\s+2 of 2", results), results
        assert "1 without a step" in results  # the hover run: counted, not measured
        assert set(flight.last_result["controllers"]) == {"snn", "pid"}
        assert "Traceback" not in screen_text(app)
        assert not errors(app), errors(app)
    with capsys.disabled():  # the measured figures, for whoever reads the test log
        print({"timings_s": {k: round(v, 1) for k, v in timings.items()}, "snn_share": snn_share})
        print("snn_link.status while airborne (values, counts):", link_status)
        print(results)
