"""The deck tab against deck_sim (the deck's firmware logic on the host): status, upload with
confirmation and verification, and downloading the deck's log."""

from __future__ import annotations

import pytest
from tui_helpers import SIZE, click, connect_sim, errors, log_text, press, run_async, wait_for

from crazyflie_sim.deck.sim_process import DECK_SIM
from groundstation.deck.decklog import read_decklog
from groundstation.tui.confirm import ConfirmScreen
from training.config import resolve_config
from training.models import write_model_dir
from training.train import build_model

pytestmark = pytest.mark.skipif(not DECK_SIM.is_file(), reason=f"{DECK_SIM} not built")


def tiny_model(path):
    params = build_model(resolve_config("default")).to_params()  # the deck's network size
    write_model_dir(path, params, "tui-test")
    return path


@run_async
async def test_deck_status_upload_and_log(make_app, tmp_path):
    model = tiny_model(tmp_path / "model")
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "5")
        await click(pilot, "#deck-sim-button")
        status = app.query_one("#deck-status")
        shown = await wait_for(pilot, lambda: "USB protocol" in str(status.render()) or errors(app))
        assert shown, log_text(app)
        assert not errors(app), errors(app)
        assert "active weights" in str(status.render())
        app.query_one("#deck-weights").value = str(model)
        await click(pilot, "#deck-upload-button")
        assert await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await press(pilot, "y")
        assert await wait_for(pilot, lambda: "verified" in log_text(app) or errors(app)), log_text(app)
        assert not errors(app), errors(app)
        blob = (model / "weights.snnw").read_bytes()
        crc_field = int.from_bytes(blob[-4:], "little")  # the CRC IDENTIFY reports (docs/usb-protocol.md)
        assert f"CRC 0x{crc_field:08X}" in str(app.query_one("#deck-status").render())
        assert "generation 1" in str(app.query_one("#deck-status").render())
        await click(pilot, "#deck-log-button")
        assert await wait_for(pilot, lambda: "log records saved" in log_text(app) or errors(app)), log_text(
            app
        )
        log = read_decklog(tmp_path / "data" / "deck-logs" / "deck.decklog")
        assert log.records.dtype.names and "t_us" in log.records.dtype.names
        await click(pilot, "#deck-log-button")  # the file exists now: asked first, and "no" keeps it
        assert await wait_for(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await press(pilot, "escape")
        assert await wait_for(pilot, lambda: "not overwritten" in log_text(app))


@run_async
async def test_a_bad_weights_file_is_refused_before_anything_is_sent(make_app, tmp_path):
    bad = tmp_path / "bad.snnw"
    bad.write_bytes(b"not a blob at all")
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "5")
        await click(pilot, "#deck-sim-button")
        assert await wait_for(pilot, lambda: "USB protocol" in str(app.query_one("#deck-status").render()))
        app.query_one("#deck-weights").value = str(bad)
        await click(pilot, "#deck-upload-button")
        await press(pilot, "y")
        assert await wait_for(pilot, lambda: errors(app))
        assert "bad.snnw" in errors(app)[-1]


@run_async
async def test_weights_of_another_shape_are_refused_naming_both(make_app, tmp_path):
    params = build_model(resolve_config("tiny")).to_params()
    write_model_dir(tmp_path / "tiny", params, "tiny")
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "5")
        await click(pilot, "#deck-sim-button")
        status = app.query_one("#deck-status")
        assert await wait_for(pilot, lambda: "USB protocol" in str(status.render()))
        app.query_one("#deck-weights").value = str(tmp_path / "tiny")
        await click(pilot, "#deck-upload-button")
        await press(pilot, "y")
        assert await wait_for(pilot, lambda: errors(app))
        assert "shape" in errors(app)[-1] and str(tuple(params.n_units)) in errors(app)[-1], errors(app)


@run_async
async def test_flashing_a_missing_hex_is_refused_without_asking(make_app, tmp_path):
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "5")
        app.query_one("#deck-hex").value = str(tmp_path / "nothing.hex")
        await click(pilot, "#deck-flash-button")
        assert await wait_for(pilot, lambda: errors(app))
        assert "nothing.hex" in errors(app)[-1]
        assert not isinstance(app.screen, ConfirmScreen)


@run_async
async def test_a_simulator_without_a_deck_says_so_and_leaves_the_port_alone(make_app):
    app = make_app()  # sim://0 of the plain fleet (no --sim-deck): no deck flies on it
    async with app.run_test(size=SIZE) as pilot:
        await connect_sim(pilot, app)
        await press(pilot, "5")
        where = app.query_one("#deck-where")
        assert await wait_for(pilot, lambda: "carries no simulated deck" in str(where.render()))
        assert "--sim-deck" in str(where.render()) and "Start separate deck_sim" in str(where.render())
        assert app.query_one("#deck-port").value == ""
        assert not errors(app), errors(app)
