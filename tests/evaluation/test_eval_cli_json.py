"""``groundstation evaluate --json`` prints strict JSON: an undefined figure (yaw D, whose PID target is
constantly zero) is null, never NaN, which strict parsers (jq, JSON.parse) reject."""

from __future__ import annotations

import json

from groundstation.cli import main
from training.data.synthetic import write_synthetic_dataset


def _strict(text: str) -> dict:
    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_evaluate_json_is_strict_and_null_where_undefined(tmp_path, capsys):
    flights = write_synthetic_dataset(tmp_path / "synth", seed=3, n_flights=2, duration_s=12.0)
    assert main(["evaluate", "--model", "pid", "--data", *map(str, flights), "--json"]) == 0
    report = _strict(capsys.readouterr().out)
    assert report["roll"]["p"]["r"] > 0.999
    assert report["yaw"]["d"]["r"] is None and report["yaw"]["d"]["nmse"] is None
