"""The shipped real-flight model (models/real, `make train-real`) on the held-out flights it never saw:
the issue's bars on roll and pitch, and its recorded recipe is the preset's."""

from __future__ import annotations

import json

from training.config import preset_config
from training.evaluation import evaluate
from training.models import resolve_model

HELD_OUT = ("snn_flown/log06", "snn_flown/log07", "pid_flown/log05", "pid_flown/log06")
BARS = {"p": 0.95, "i": 0.90, "d_band": 0.80, "sum": 0.95}


def test_models_real_meets_the_bars_on_held_out_flights(shared_data, repo_root):
    model_dir = repo_root / "models" / "real"
    meta = json.loads((model_dir / "model.json").read_text())
    assert not set(HELD_OUT) & set(meta["training"]["train_flights"] + meta["training"]["val_flights"])
    assert meta["training"]["config"] == preset_config("real").to_json()
    suite = shared_data / "crazyflie-suite"
    report = evaluate(resolve_model(str(model_dir)), [suite / name for name in HELD_OUT])
    assert [f.skipped for f in report.flights] == [None] * 4
    for axis in ("roll", "pitch"):
        for term, bar in BARS.items():
            assert report.scores[axis][term]["r"] >= bar, (axis, term, report.scores[axis][term])
