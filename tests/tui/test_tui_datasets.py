"""Datasets: browsing with manifests, recording the monitoring preset from sim://0, refusing the
training-grade preset on firmware without the 500 Hz stream, and importing a µSD log."""

from __future__ import annotations

import re
from pathlib import Path

from tui_helpers import SIZE, click, connect_sim, errors, log_text, press, run_async, screen_text, wait_for

from training.data.dataset import open_dataset
from training.data.synthetic import write_synthetic_dataset


def counted(counters) -> int:
    """The samples the recording's counters line shows (0 before the first line)."""
    shown = re.search(r"(\d+) samples,", str(counters.render()))
    return int(shown[1]) if shown else 0


@run_async
async def test_browse_lists_datasets_and_shows_the_manifest(make_app, tmp_path):
    write_synthetic_dataset(tmp_path / "data" / "datasets" / "synth", seed=1, n_flights=2, duration_s=3.0)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "3")
        table = app.query_one("#dataset-table")
        assert await wait_for(pilot, lambda: table.row_count == 2)
        table.focus()
        table.move_cursor(row=1)
        manifest = app.query_one("#dataset-manifest")
        assert await wait_for(pilot, lambda: "flight_001" in str(manifest.render()))
        assert '"rate_hz": 500.0' in str(manifest.render())
        assert await wait_for(pilot, lambda: "synthetic" in screen_text(app))


@run_async
async def test_record_monitoring_from_the_simulator(make_app, tmp_path):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        await press(pilot, "3")
        await press(pilot, "f8")
        counters = app.query_one("#record-counters")
        assert await wait_for(pilot, lambda: counted(counters) > 50)
        assert app.query_one("#datasets-pane").recording
        shown = counted(counters)
        await press(pilot, "f8")
        assert await wait_for(pilot, lambda: "recording written to" in log_text(app)), log_text(app)
        path = Path(log_text(app).split("recording written to ")[-1].splitlines()[0])
        dataset = open_dataset(path)
        assert dataset.source_kind == "logblocks" and not dataset.synchronous
        assert dataset.n_samples >= shown  # what the counters showed, and what came until the stop
        assert {"gyro.x", "controller.rollRate"} <= set(dataset.columns())
        assert app.query_one("#dataset-table").row_count == 1  # the list was refreshed
        assert not errors(app)


@run_async
async def test_record_training_grade_from_the_patched_simulator(make_app, patched_sim_uri):
    app = make_app(uri=patched_sim_uri)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "f6")
        assert await wait_for(pilot, lambda: app.status.samples > 10), log_text(app)
        assert app.status.controller == "PID" and app.status.deck_link == "no deck"  # patched, no deck
        assert await wait_for(pilot, lambda: "deck link no deck" in screen_text(app))
        await press(pilot, "3")
        app.query_one("#record-preset").value = "training"
        await click(pilot, "#record-button")
        counters = app.query_one("#record-counters")
        assert await wait_for(pilot, lambda: counted(counters) > 300)
        shown = counted(counters)
        await click(pilot, "#record-button")
        assert await wait_for(pilot, lambda: "recording written to" in log_text(app)), log_text(app)
        path = Path(log_text(app).split("recording written to ")[-1].splitlines()[0])
        dataset = open_dataset(path)
        assert dataset.source_kind == "appchannel" and dataset.synchronous and dataset.rate_hz == 500.0
        assert dataset.n_samples >= shown
        assert not errors(app), errors(app)


@run_async
async def test_training_grade_needs_the_patched_firmware(make_app, tmp_path):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        await press(pilot, "3")
        app.query_one("#record-preset").value = "training"
        await click(pilot, "#record-button")
        assert await wait_for(pilot, lambda: errors(app))
        assert "snn_ctl.stream" in errors(app)[0]
        assert not app.query_one("#datasets-pane").recording
        assert "Traceback" not in screen_text(app)


@run_async
async def test_import_a_usd_log(make_app, tmp_path, shared_data):
    log = shared_data / "crazyflie-suite" / "pid_flown" / "log00"
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "3")
        app.query_one("#import-logs").value = str(log)
        await click(pilot, "#import-button")
        assert await wait_for(pilot, lambda: "samples" in log_text(app) or errors(app)), log_text(app)
        assert not errors(app), errors(app)
        assert await wait_for(pilot, lambda: app.query_one("#dataset-table").row_count == 1)
        assert open_dataset(tmp_path / "data" / "datasets" / "pid_flown-log00").n_samples > 1000
