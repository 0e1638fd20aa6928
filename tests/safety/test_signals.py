"""SIGTERM and SIGHUP stop ``fly``, ``record`` and ``train`` as SIGINT does, through one helper
(``groundstation.cli.signals.cancel_on_signals``) and a CancelToken: a flight lands and its run files
are kept, a recording closes its dataset, training keeps the best model so far."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from groundstation.cli.signals import cancel_on_signals
from neurocf_common.cancel import CancelToken

REPO_ROOT = Path(__file__).resolve().parents[2]
MAIN = "import sys; from groundstation.cli import main; sys.exit(main())"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_each_signal_cancels_the_token_once_then_the_second_token(signum):
    token, again = CancelToken(), CancelToken()
    before = signal.getsignal(signum)
    with cancel_on_signals(token, again=again):
        os.kill(os.getpid(), signum)
        assert token.wait(5.0) and token.reason == signal.Signals(signum).name and not again.cancelled
        os.kill(os.getpid(), signum)
        assert again.wait(5.0) and again.reason.endswith("again")
    assert signal.getsignal(signum) is before


def test_off_the_main_thread_the_block_runs_without_handlers():
    seen = []

    def work():
        with cancel_on_signals(CancelToken()) as token:
            seen.append(token.cancelled)

    thread = threading.Thread(target=work)
    thread.start()
    thread.join()
    assert seen == [False]


def _wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_sigterm_during_fly_lands_and_keeps_the_run(tmp_path):
    signum = signal.SIGTERM  # SIGHUP and SIGINT take the same path (the helper's test above)
    out = tmp_path / "runs"
    log = tmp_path / "stderr.txt"
    with log.open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-c", MAIN, "fly", "hover", "--uri", "sim://0", "--controller", "pid"]
            + ["--out", str(out), "--json"],
            cwd=REPO_ROOT,
            stdout=subprocess.PIPE,
            stderr=stderr,
            text=True,
        )
        try:
            assert _wait_for(lambda: "fly: hover: 1 runs of pid" in log.read_text(), 120), log.read_text()
            time.sleep(
                4.0
            )  # the hover: 2 s take-off to 0.5 m, then 10 s of hold; the signal comes in the hold
            process.send_signal(signum)
            stdout, _ = process.communicate(timeout=120)
        finally:
            process.kill()
    err = log.read_text()
    assert process.returncode == 1, err  # the run failed (aborted), and that is all
    assert f"{signal.Signals(signum).name}: landing" in err and "Traceback" not in err
    side = json.loads((out / "run_001.json").read_text())
    assert side["failed"] and signal.Signals(signum).name in side["failure"]
    kinds = [c["kind"] for c in side["commands"]]
    assert kinds == ["takeoff", "land", "stop"], kinds
    land, stop = side["commands"][1], side["commands"][2]
    assert 3.0 < land["time_s"] < 12.0  # in the hold, before the sequence's own landing
    assert stop["time_s"] - land["time_s"] >= land["duration_s"]  # landed, then cut
    header, *rows = (out / "run_001.csv").read_text().splitlines()
    z = np.array([float(r.split(",")[header.split(",").index("z")]) for r in rows])
    times = np.array([float(r.split(",")[0]) for r in rows])
    assert z[(times > 2.5) & (times < land["time_s"])].min() > 0.35  # it was hovering
    assert z[-1] < 0.15  # and the last sample is on the ground
    assert json.loads(stdout)["runs"] == 1 and (out / "summary.json").is_file()


def test_sigterm_during_record_closes_the_dataset(tmp_path, capsys):
    from groundstation.cli import main
    from training.data.dataset import open_dataset

    out = tmp_path / "mon"

    def terminate_once_recording() -> None:
        if _wait_for(lambda: signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, None), 60):
            if _wait_for(lambda: (out / "manifest.json").exists() or any(out.glob("*")), 30):
                time.sleep(1.5)
                os.kill(os.getpid(), signal.SIGTERM)

    killer = threading.Thread(target=terminate_once_recording, daemon=True)
    killer.start()
    code = main(["record", "--uri", "sim://5", "--out", str(out), "--preset", "monitoring"])
    killer.join(5)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "SIGTERM: stopping" in err
    dataset = open_dataset(out)
    assert dataset.n_samples > 20


def test_training_stops_at_a_cancel_and_keeps_the_best_model_so_far():
    from training.config import resolve_config
    from training.data.segments import flight_window
    from training.data.synthetic import synthetic_flight
    from training.train import TrainingData, build_model, train
    from training.windows import flight_series

    config = resolve_config("tiny", None, {"epochs": 3, "batches_per_epoch": 4, "axes": "roll"})
    model = build_model(config)
    data = TrainingData([])
    for index in range(3):
        flight = synthetic_flight([11, index], 10.0)
        data.flights.append(flight_series(flight, model.axes, flight_window(flight)))
    cancel = CancelToken()
    steps: list[int] = []

    def progress(event) -> None:
        if event.kind == "progress" and "val_loss" not in event.data:
            steps.append(event.data["step"])
            if event.data["step"] == 6:  # in the second epoch
                cancel.cancel("SIGTERM")

    result = train(data, config, progress, initial=model, cancel=cancel)
    assert result.cancelled and result.stopped_because == "SIGTERM at step 6"
    assert steps[-1] == 6 and result.best_epoch <= 1 and len(result.history) == 2


def test_sigterm_during_train_keeps_the_best_model_so_far(tmp_path, capsys):
    from groundstation.cli import main
    from training.data.synthetic import write_synthetic_dataset
    from training.models import load_model_dir

    write_synthetic_dataset(tmp_path / "data", seed=3, n_flights=3, duration_s=10.0)
    out = tmp_path / "model"

    def terminate_once_training() -> None:  # the handler is in place only while train() runs
        if _wait_for(lambda: signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, None), 120):
            os.kill(os.getpid(), signal.SIGTERM)

    killer = threading.Thread(target=terminate_once_training, daemon=True)
    killer.start()
    code = main(
        ["train", "--data", str(tmp_path / "data"), "--out", str(out), "--preset", "tiny", "--epochs", "50"]
    )
    killer.join(5)
    captured = capsys.readouterr()
    assert code == 130, captured.err
    assert "SIGTERM: stopping after this step" in captured.err
    assert "interrupted, best so far" in captured.out
    assert load_model_dir(out).meta["training"] is not None
