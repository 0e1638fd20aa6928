"""``groundstation experiment``: arguments, errors and the windup command end to end."""

from __future__ import annotations

import argparse
import json

import pytest

from groundstation.cli import experiment_cmds
from neurocf_common.errors import UserFacingError


def _parse(argv):
    parser = argparse.ArgumentParser()
    experiment_cmds.register(parser.add_subparsers())
    return parser.parse_args(argv)


def test_windup_json_and_plot(tmp_path, capsys):
    plot = tmp_path / "windup.png"
    args = _parse(["experiment", "windup", "--json", "--plot", str(plot), "--tinysnn", ""])
    assert args.handler(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= {"pid", "snn_tied", "pid_limit"}
    assert "predicted_plateau" in result["snn_tied"]
    assert plot.stat().st_size > 10_000


def test_windup_runs_extra_models(capsys):
    # the PID with half its ki saturates at half the stock limit: the extra model really ran
    args = _parse(["experiment", "windup", "--json", "--tinysnn", "", "--model", "pid:ki=250"])
    assert args.handler(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["pid:ki=250"]["plateau_ratio"] == pytest.approx(0.5, abs=0.01)


@pytest.mark.parametrize("command", ["integrator", "derivative", "windup"])
def test_plot_into_a_missing_directory_is_refused_before_any_work(tmp_path, command):
    args = _parse(["experiment", command, "--plot", str(tmp_path / "nope" / "f.png")])
    with pytest.raises(UserFacingError, match="does not exist"):
        args.handler(args)


def test_bad_budgets_and_files_are_refused(tmp_path):
    args = _parse(["experiment", "integrator", "--runs", "0"])
    with pytest.raises(UserFacingError, match="--runs"):
        args.handler(args)
    args = _parse(["experiment", "windup", "--tinysnn", str(tmp_path / "missing.pt")])
    with pytest.raises(UserFacingError, match="no such file"):
        args.handler(args)
    args = _parse(["experiment", "derivative", "--plot", str(tmp_path / "f.svg")])
    with pytest.raises(UserFacingError, match="PNG"):
        args.handler(args)
