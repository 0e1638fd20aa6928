"""The real-flight recipe: the preset resolves, its held-out flights are never trained on (the recipe's
flights), the Makefile target skips cleanly without the data; the default recipe deploys the stratified
generator."""

from __future__ import annotations

import subprocess
from pathlib import Path

import yaml

from training.config import preset_config

REPO = Path(__file__).resolve().parents[2]
HELD_OUT = {"snn_flown/log06", "snn_flown/log07", "pid_flown/log05", "pid_flown/log06"}


def _real_train_flights() -> set[str]:
    return set(yaml.safe_load((REPO / "training" / "recipes" / "real_model.yaml").read_text())["flights"])


def test_the_real_preset_is_the_flying_recipe_and_validates_on_training_flights():
    config = preset_config("real")
    assert config.rng_kind == "ctrhash32s" and dict(config.readout_tau) == {"p": 0.2, "d": 0.5}
    assert config.d_target_cutoff_hz == 20.0 and config.loss_sum == 1.0
    train = _real_train_flights()
    assert len(train) == 7 and not train & HELD_OUT
    assert set(config.val_flights) <= train


def test_train_real_skips_with_a_message_when_the_data_is_absent(tmp_path):
    out = subprocess.run(
        ["make", "-s", "-o", "setup", "train-real", f"SUITE={tmp_path / 'absent'}"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "skipped" in out.stdout and "absent" in out.stdout


def test_the_default_recipe_and_model_use_the_stratified_generator():
    recipe = yaml.safe_load((REPO / "training" / "recipes" / "default.yaml").read_text())
    assert recipe["train"]["rng_kind"] == "ctrhash32s"
    blob = (REPO / "models" / "default" / "weights.snnw").read_bytes()
    assert blob[12] == 2
