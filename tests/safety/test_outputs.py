"""Outputs: run files are written whole or not at all, a run the output cannot take is kept in a rescue
directory (and said so), a model the output cannot take likewise; and the ground station's flight core
never imports the simulator."""

from __future__ import annotations

import argparse
import errno
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from groundstation.flight import runs
from groundstation.flight.trace import Command, FlightTrace
from neurocf_common.cancel import CancelToken

REPO_ROOT = Path(__file__).resolve().parents[2]


def _trace() -> FlightTrace:
    t = np.linspace(0.0, 1.0, 11)
    return FlightTrace(
        time_s=t,
        columns={"x": t, "y": 0 * t, "z": t / 2},
        commands=[Command(0.0, "takeoff", (0.0, 0.0, 0.5), 1.0), Command(1.0, "stop")],
        controller="pid",
        failed=True,
        failure="SIGTERM",
    )


def test_a_run_the_output_cannot_take_is_kept_in_a_rescue_directory(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    blocked = tmp_path / "a-file"
    blocked.write_text("not a directory")
    path, note = runs.keep_run(blocked / "runs", 1, _trace(), "hover")
    assert path.parent.parent == tmp_path / "tmp" and path.is_file()
    assert f"could not write to {blocked / 'runs'}" in note and f"kept in {path.parent}" in note
    assert runs.read_run(path).failure == "SIGTERM"


def test_a_full_disk_leaves_no_half_run_file(tmp_path, monkeypatch):
    real_open = Path.open

    def full(self, mode="r", *args, **kwargs):
        stream = real_open(self, mode, *args, **kwargs)
        if "w" in mode and self.name.endswith(".tmp") and "run_001.csv" in self.name:
            stream.write("time_s,x\n0.0,")
            stream.close()
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return stream

    monkeypatch.setattr(Path, "open", full)
    with pytest.raises(OSError, match="No space"):
        runs.write_run(tmp_path, 1, _trace(), "hover")
    assert not (tmp_path / "run_001.csv").exists()  # the side file may exist; without its CSV it is no run
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_a_model_the_output_cannot_take_is_saved_elsewhere_and_said_where(tmp_path, monkeypatch, capsys):
    from groundstation.cli import train_cmds
    from training.config import resolve_config
    from training.data.segments import flight_window
    from training.data.synthetic import synthetic_flight
    from training.models import load_model_dir
    from training.train import TrainingData, build_model, train
    from training.windows import flight_series

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    config = resolve_config("tiny", None, {"epochs": 1, "batches_per_epoch": 2, "axes": "roll"})
    model = build_model(config)
    data = TrainingData([])
    for index in range(2):
        flight = synthetic_flight([5, index], 10.0)
        data.flights.append(flight_series(flight, model.axes, flight_window(flight)))
    result = train(data, config, initial=model, cancel=CancelToken())
    out = tmp_path / "full-disk" / "model"
    args = argparse.Namespace(name=None, force=False)
    rescue = train_cmds._rescue(
        result, config, data, args, out, OSError(errno.ENOSPC, "No space left on device")
    )
    assert rescue.parent == tmp_path and load_model_dir(rescue).meta["name"] == "model"
    line = capsys.readouterr().err.strip()
    assert line == f"error: cannot write the model to {out} (No space left on device); saved it in {rescue}"


def test_the_flight_core_never_imports_the_simulator():
    code = (
        "import json, sys\n"
        "import groundstation.flight.sequence, groundstation.flight.safety, groundstation.flight.runner\n"
        "import groundstation.flight.runs, groundstation.flight.fly\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith(('crazyflie_sim', 'flightlab')))))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
