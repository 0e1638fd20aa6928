"""Training from the TUI on synthetic 500 Hz flights: progress and loss curve, the evaluation table,
export; and cancelling keeps the best model so far."""

from __future__ import annotations

from tui_helpers import SIZE, click, errors, log_text, press, run_async, wait_for

from training.data.synthetic import write_synthetic_dataset
from training.models import resolve_model


@run_async
async def test_train_evaluate_and_export(make_app, tmp_path):
    data = tmp_path / "data" / "datasets"
    write_synthetic_dataset(data, seed=3, n_flights=3, duration_s=9.0)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "4")
        app.query_one("#train-preset").value = "tiny"
        await click(pilot, "#train-start")
        pane = app.query_one("#training-pane")
        assert await wait_for(pilot, lambda: pane.outcome is not None or errors(app)), log_text(app)
        assert not errors(app), errors(app)
        assert not pane.outcome.cancelled
        assert pane.step_losses and pane.epoch_losses  # the loss curve got both kinds of points
        assert app.query_one("#plot-loss").series_count >= 2
        table = str(app.query_one("#train-eval").render())
        assert "roll   p" in table and "scored samples" in table
        assert app.query_one("#train-progress").percentage == 1.0
        model_dir = tmp_path / "data" / "models" / "model"
        assert resolve_model(str(model_dir)).kind == "snn"
        await click(pilot, "#train-export")
        assert await wait_for(pilot, lambda: "wrote " in log_text(app)), log_text(app)
        assert resolve_model(str(tmp_path / "data" / "models" / "model.snnw")).kind == "snn"


@run_async
async def test_cancel_keeps_the_best_model(make_app, tmp_path):
    write_synthetic_dataset(tmp_path / "data" / "datasets", seed=3, n_flights=3, duration_s=9.0)
    app = make_app()
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "4")
        app.query_one("#train-preset").value = "tiny"
        app.query_one("#train-epochs").value = "500"
        await click(pilot, "#train-start")
        pane = app.query_one("#training-pane")
        assert await wait_for(pilot, lambda: len(pane.step_losses) >= 3), log_text(app)
        await click(pilot, "#train-cancel")
        assert await wait_for(pilot, lambda: pane.outcome is not None or errors(app)), log_text(app)
        assert pane.outcome.cancelled
        assert "cancelled, best so far" in pane.outcome.summary
        assert len(pane.step_losses) < 500 * 3
        assert (tmp_path / "data" / "models" / "model" / "model.json").is_file()
