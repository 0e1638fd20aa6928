"""``groundstation bench train``: both throughputs measured in one run, JSON shape, no-snnTorch message."""

from __future__ import annotations

import argparse
import json

import pytest

from groundstation.cli import bench_cmds
from training import train_bench as bench


def _parse(argv):
    parser = argparse.ArgumentParser()
    bench_cmds.register(parser.add_subparsers())
    return parser.parse_args(argv)


def test_bench_train_json_reports_both_and_their_ratio(capsys):
    pytest.importorskip("snntorch")
    args = _parse(["bench", "train", "--json", "--steps", "20", "--batch", "2", "--repeats", "1"])
    assert args.handler(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["ours_steps_per_s"] > 0 and result["snntorch_steps_per_s"] > 0
    assert result["ratio"] == pytest.approx(result["ours_steps_per_s"] / result["snntorch_steps_per_s"])
    assert (result["batch"], result["steps"]) == (2, 20)


def test_the_baseline_produces_terms_with_gradients():
    pytest.importorskip("snntorch")
    model = bench.SnnTorchBaseline()
    setpoint, measured = bench._inputs(5, 2, 3, 0)
    terms = model(setpoint, measured)
    assert terms.shape == (5, 2, 3, 3)
    terms.pow(2).mean().backward()
    assert model.params[0]["w_out"].grad is not None


def test_without_snntorch_the_command_says_so_and_measures_ours(capsys, monkeypatch):
    monkeypatch.setattr(bench, "snntorch_available", lambda: False)
    args = _parse(["bench", "train", "--steps", "10", "--batch", "2", "--repeats", "1"])
    assert args.handler(args) == 0
    captured = capsys.readouterr()
    assert "pip install snntorch==1.0.0" in captured.err
    assert "ours" in captured.out and "snnTorch " not in captured.out
