import hashlib
import json
from pathlib import Path

import pytest
import torch

from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressEvent
from training.config import TrainConfig, apply_overrides, preset_config
from training.models import load_model_dir
from training.recipes.default_model import build
from training.train import lr_factor, save_model, train

SMALL = {  # the full-size network, a few short steps: the initialisation is good, so training must help
    "epochs": 3,
    "batches_per_epoch": 5,
    "batch_size": 4,
    "window_steps": 100,
    "val_max_steps": 1500,
}


def _config(**extra) -> TrainConfig:
    return apply_overrides(TrainConfig(), {**SMALL, **extra}, "test")


def test_short_training_reduces_validation_loss(small_data):
    events: list[ProgressEvent] = []
    result = train(small_data, _config(), events.append)
    initial = result.history[0]["val"]["loss"]
    assert result.best_epoch > 0
    assert result.best_val["loss"] < 0.9 * initial
    assert events[0].kind == "started" and events[-1].kind == "finished"
    steps = [e for e in events if e.kind == "progress" and "loss" in e.data]
    assert len(steps) == 15 and steps[-1].fraction == 1.0
    assert all(e.data["eta_s"] is not None for e in steps)
    assert len(result.val_names) == 1 and result.val_names[0] not in result.train_names


@pytest.mark.parametrize("batching", ["streams", "windows"])
def test_training_is_reproducible(small_data, batching):
    config = apply_overrides(preset_config("tiny"), {"batching": batching}, "test")
    first = train(small_data, config).model.state_dict()
    second = train(small_data, config).model.state_dict()
    assert first.keys() == second.keys()
    assert all(torch.equal(first[k], second[k]) for k in first)


def test_cancel_keeps_the_best_parameters(small_data):
    config = preset_config("tiny")
    calls = {"n": 0}

    def interrupt(event):
        if event.kind == "progress":
            calls["n"] += 1
            if calls["n"] == 2:
                raise KeyboardInterrupt

    result = train(small_data, config, interrupt)
    assert result.cancelled and result.best_epoch == 0
    assert "interrupted" in result.stopped_because


def test_model_directory_is_written_and_loads(small_data, tmp_path):
    config = preset_config("tiny")
    result = train(small_data, config)
    directory = save_model(tmp_path / "m", result, config, small_data, created="2026-01-01T00:00:00Z")
    loaded = load_model_dir(tmp_path / "m")
    assert loaded.params.n_units == (8, 8, 16)
    meta = json.loads((tmp_path / "m" / "model.json").read_text())
    training = meta["training"]
    assert training["seed"] == config.seed and training["config"]["epochs"] == 2
    assert set(training["normalisation"]["target_scale"]) == {"roll", "pitch", "yaw"}
    assert (tmp_path / "m" / "checkpoint.pt").is_file()
    assert (
        directory.params.model_id
        == hashlib.sha256((tmp_path / "m" / "model.json").read_bytes()).digest()[:16]
    )


def test_recipe_rebuilds_bit_for_bit(tmp_path):
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(
        "name: tiny\ncreated: '2026-01-01T00:00:00Z'\n"
        "synthetic: {seed: 5, n_flights: 3, duration_s: 9.0, kind: mixed}\n"
        "train: {preset: tiny, seed: 3}\n"
    )
    blobs = [build(recipe, tmp_path / f"out{i}") for i in range(2)]
    digests = [hashlib.sha256(b.read_bytes()).hexdigest() for b in blobs]
    assert digests[0] == digests[1]
    assert (tmp_path / "out0" / "model.json").read_bytes() == (tmp_path / "out1" / "model.json").read_bytes()


def test_lr_schedules():
    assert lr_factor("constant", 0.7, 0.1) == 1.0
    assert lr_factor("cosine", 0.0, 0.1) == pytest.approx(1.0)
    assert lr_factor("cosine", 1.0, 0.1) == pytest.approx(0.1)
    assert lr_factor("step", 0.5, 0.1) == 0.5


def test_config_errors_name_the_source(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("epochz: 3\n")
    from training.config import load_config_file

    with pytest.raises(UserFacingError, match=r"bad.yaml: unknown setting\(s\) epochz"):
        load_config_file(bad)
    bad.write_text("epochs: many\n")
    with pytest.raises(UserFacingError, match="epochs = 'many' has the wrong type"):
        load_config_file(bad)
    bad.write_text("lr_schedule: sawtooth\n")
    with pytest.raises(UserFacingError, match="lr_schedule"):
        load_config_file(bad)


def test_shipped_default_model_loads(repo_root: Path):
    model = load_model_dir(repo_root / "models" / "default")
    assert model.params.n_units == (80, 80, 160)
    assert len(model.params.param_sets) == 3
    losses = model.meta["training"]["validation_losses"]
    assert losses["best"]["loss"] < 0.8 * losses["per_epoch"][0]["val"]["loss"]  # training helped
