"""The whole loop on the simulator, through the CLI in one process (one shared fleet of sim:// Crazyflies):

flight -> dataset (radio: monitoring and the 500 Hz training stream; the simulated µSD card, switched on
over cflib, then ``import-usd``) -> ``train`` (a tiny config) -> ``export`` -> ``deck upload`` to the
deck_sim in the loop (read back, identify shows the new CRC) -> ``fly paper-step`` with the SNN and with
the PID in real time -> ``report`` (summary and plot).

The fleet is the one ``groundstation --sim-deck --sim-usd DIR`` makes: sim://0 carries the SNN firmware
patch, a real-time deck_sim and a µSD card (``DIR/0``). The flight recorded for training is flown by a
"pilot" thread through the simulated Crazyflie's own high-level commander while ``record`` holds the radio
link (one client per Crazyflie, as on the radio). Position figures are printed, not asserted tightly: the
briefly trained model is judged on completion and on the SNN having been in control.
"""

from __future__ import annotations

import csv
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from crazyflie_sim.registration import registered, unregister
from groundstation.cli import main
from groundstation.crazyflie.link import connect
from groundstation.crazyflie.params import set_param
from training.data.dataset import open_dataset
from training.data.flight import load_flight, require_training_grade
from training.data.segments import flight_window
from training.windows import recomputed_pid_terms

pytestmark = pytest.mark.slow

URI = "sim://0"
SNN_ROLL_PITCH = 0b011  # snn_link.active: bit 0 roll, bit 1 pitch
# what the simulated µSD card logs at 500 Hz: the training channels, the PID terms and the thrust
USD_CONFIG = "\n".join(
    [
        "1",
        "4096",
        "log",
        "0",
        "on:fixedFrequency",
        "500",
        "1",
        "controller.rollRate",
        "controller.pitchRate",
        "controller.yawRate",
        "gyro.x",
        "gyro.y",
        "gyro.z",
        *(f"pid_rate.{axis}_out{term}" for axis in ("roll", "pitch", "yaw") for term in "PID"),
        "controller.cmd_thrust",
        "",
    ]
)
# Tiny but deployable: the deck's compiled shape (the default 40 groups per pathway), one short epoch.
TRAIN_CONFIG = """seed: 1
epochs: 1
batches_per_epoch: 2
batch_size: 2
window_steps: 50
val_max_steps: 500
patience: 1
"""
RECORD_S = 15.0


@pytest.fixture
def sim_cli(tmp_path):
    """Fresh in-process fleet for ``main(["--sim-deck", "--sim-usd", cards, ...])``; closed afterwards."""
    cards = tmp_path / "cards"
    (cards / "0").mkdir(parents=True)
    (cards / "0" / "config.txt").write_text(USD_CONFIG)  # read when the Crazyflie boots
    unregister()  # another test's fleet must not answer sim://

    def run(*args: str) -> int:
        return main(["--sim-deck", "--sim-usd", str(cards), *args])

    try:
        yield run, cards / "0"
    finally:
        unregister()


def _pilot(sim, start_s: float) -> threading.Thread:
    """A PID flight with some motion, through the Crazyflie's own commander (the radio is busy)."""

    def fly() -> None:
        time.sleep(start_s)
        sim.notify_setpoint_stop()  # cflib's close_link left a zero low-level setpoint: relax it, as fly does
        # Motors off (the stop, as fly does after landing) more than 2 s before record closes its link:
        # cflib's close sends a zero setpoint, and one that ages while the supervisor still counts the
        # Crazyflie as flying (motors ran within 2 s) trips its watchdog and locks it, as on the firmware.
        plan = [
            (0.0, lambda: sim.hl_takeoff(0.8, 1.5)),
            (3.0, lambda: sim.hl_go_to(0.3, 0.0, 0.8, 0.0, 1.5)),
            (5.5, lambda: sim.hl_go_to(0.0, 0.2, 0.9, 0.0, 1.5)),
            (7.5, lambda: sim.hl_go_to(0.0, 0.0, 0.8, 0.0, 1.0)),
            (9.0, lambda: sim.hl_land(0.0, 1.5)),
            (10.8, sim.hl_stop),
        ]
        t0 = time.monotonic()
        for at_s, command in plan:
            time.sleep(max(0.0, t0 + at_s - time.monotonic()))
            assert command() == 0, "the simulated planner refused a command"

    thread = threading.Thread(target=fly, name="e2e-pilot", daemon=True)
    thread.start()
    return thread


def _read_run(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


def _airborne(run: dict[str, np.ndarray]) -> np.ndarray:
    """Samples with the Crazyflie above 0.5 m: mid-flight, away from the take-off and the landing."""
    return np.nan_to_num(run["z"], nan=0.0) > 0.5


def test_the_whole_loop_on_the_simulator(sim_cli, tmp_path, capsys):
    cli, card = sim_cli
    timings: dict[str, float] = {}

    # 1a. monitoring: cflib log blocks, 100 Hz, not training-grade
    t = time.monotonic()
    assert (
        cli(
            "record",
            "--uri",
            URI,
            "--out",
            str(tmp_path / "mon"),
            "--preset",
            "monitoring",
            "--duration",
            "1.5",
        )
        == 0
    )
    monitoring = open_dataset(tmp_path / "mon")
    assert monitoring.source_kind == "logblocks" and not monitoring.synchronous
    assert 100 <= monitoring.n_samples <= 200

    # 1b. the µSD card on over cflib, then the 500 Hz stream recorded during a PID flight
    with connect(URI) as link:
        set_param(link.cf, "usd.logging", 1)
    sim = registered().fleet.sim(0)  # the fleet main() registered for --sim-deck --sim-usd
    assert sim.usd is not None and sim.usd.enabled
    pilot = _pilot(sim, start_s=1.0)
    stream_dir = tmp_path / "stream"
    assert (
        cli(
            "record",
            "--uri",
            URI,
            "--out",
            str(stream_dir),
            "--preset",
            "training",
            "--duration",
            str(RECORD_S),
        )
        == 0
    )
    pilot.join(timeout=5.0)
    assert not pilot.is_alive()
    with connect(URI) as link:
        set_param(link.cf, "usd.logging", 0)
    timings["record"] = time.monotonic() - t
    stream = open_dataset(stream_dir)
    require_training_grade(stream)
    assert stream.source_kind == "appchannel" and stream.n_samples >= 0.9 * 500 * RECORD_S
    assert stream.columns()["armed"].any(), "the stream never saw thrust: the pilot did not fly"

    logs = sorted(p for p in card.iterdir() if p.name.startswith("log"))
    assert [p.name for p in logs] == ["log00"]
    usd_out = tmp_path / "usd"
    assert cli("import-usd", str(logs[0]), "--out", str(usd_out)) == 0
    (usd_dataset,) = [p for p in usd_out.iterdir() if p.is_dir()]
    usd = open_dataset(usd_dataset)
    require_training_grade(usd)
    stream_flight, usd_flight = load_flight(stream_dir), load_flight(usd_dataset)
    assert usd.source_kind == "usd" and usd.n_samples >= 500 * RECORD_S
    assert np.asarray(usd.columns()["controller.cmd_thrust"]).max() > 0

    # the stream logs no PID terms: training recomputes them; on the same flight they match the card's
    common, on_stream, on_card = np.intersect1d(
        stream_flight.timestamp_us, usd_flight.timestamp_us, return_indices=True
    )
    assert len(common) > 500 * (RECORD_S - 3)
    recomputed = recomputed_pid_terms(stream_flight, flight_window(stream_flight))[on_stream]
    # The wire's 0.1 deg/s quantisation is the only difference; D differentiates it (a 0.1 deg/s step is
    # a 50 deg/s² spike at 500 Hz), so D's agreement is the loosest (measured 0.9898-0.999 over runs).
    bounds = (0.99, 0.99, 0.97)
    for k, logged in enumerate((usd_flight.pid_p, usd_flight.pid_i, usd_flight.pid_d)):
        for axis in (0, 1):  # roll, pitch
            assert np.corrcoef(recomputed[:, axis, k], logged[on_card, axis])[0, 1] > bounds[k]

    # 2. train briefly on the two training-grade flights, export the blob
    config = tmp_path / "tiny.yaml"
    config.write_text(TRAIN_CONFIG)
    model = tmp_path / "model"
    t = time.monotonic()
    assert (
        cli(
            "train", "--data", str(stream_dir), str(usd_dataset), "--out", str(model), "--config", str(config)
        )
        == 0
    )
    timings["train"] = time.monotonic() - t
    assert timings["train"] < 60.0
    trained = json.loads((model / "model.json").read_text())["training"]
    assert sorted(trained["train_flights"] + trained["val_flights"]) == ["0/log00", "stream"]
    assert trained["skipped_data"] == [] and trained["epochs_run"] == 1
    assert math.isfinite(trained["validation_losses"]["per_epoch"][-1]["train_loss"])
    blob = tmp_path / "trained.snnw"
    assert cli("export", str(model), "--out", str(blob)) == 0
    blob_bytes = blob.read_bytes()
    blob_crc = int.from_bytes(blob_bytes[-4:], "little")

    # 3. upload to the deck in the loop over its USB pty; identify shows the new blob
    capsys.readouterr()
    assert cli("deck", "status", "--json", "--port", URI) == 0
    before = json.loads(capsys.readouterr().out)["identity"]
    assert before["blob_crc"] != blob_crc
    assert cli("deck", "upload", str(blob), "--port", URI) == 0
    assert "read back and verified" in capsys.readouterr().out
    assert cli("deck", "status", "--json", "--port", URI) == 0
    after = json.loads(capsys.readouterr().out)["identity"]
    assert (after["blob_crc"], after["blob_size"]) == (blob_crc, len(blob_bytes))
    assert after["generation"] > before["generation"]

    # 4. the paper's step test, SNN then PID, in real time on the deck-equipped Crazyflie
    summaries = {}
    for controller in ("snn", "pid"):
        out = tmp_path / f"fly_{controller}"
        t = time.monotonic()
        code = cli(
            "fly",
            "paper-step",
            "--uri",
            URI,
            "--controller",
            controller,
            "--runs",
            "1",
            "--json",
            "--out",
            str(out),
        )
        timings[f"fly {controller}"] = time.monotonic() - t
        summaries[controller] = json.loads(capsys.readouterr().out)
        assert code == 0, f"the {controller} run failed: {(out / 'run_001.json').read_text()}"
        assert (summaries[controller]["runs"], summaries[controller]["failed"]) == (1, 0)
        run_meta = json.loads((out / "run_001.json").read_text())
        assert run_meta["controller"] == controller and not run_meta["failed"]

    snn_run, pid_run = (_read_run(tmp_path / f"fly_{c}" / "run_001.csv") for c in ("snn", "pid"))
    for run in (snn_run, pid_run):
        assert _airborne(run).sum() > 100 * 15, "less than 15 s above 0.5 m"
        assert np.nanmax(run["x"]) > 0.4  # the step to x = 0.5 m was flown
    snn_air, pid_air = _airborne(snn_run), _airborne(pid_run)
    snn_active = snn_run["snn_link.active"][snn_air].astype(int)
    snn_share = float(np.mean((snn_active & SNN_ROLL_PITCH) == SNN_ROLL_PITCH))
    assert snn_share > 0.95, f"the SNN drove roll and pitch in only {snn_share:.1%} of the airborne samples"
    assert np.all(snn_run["snn_link.status"][snn_air] == 1)  # link OK: no timeout, no bad data
    assert np.all(pid_run["snn_link.active"][pid_air] == 0)
    for term in ("rollrate_p", "pitchrate_d"):  # the deck's terms were live, not a stuck reply
        assert np.nanstd(snn_run[f"snn_pid.{term}"][snn_air]) > 0.0

    # 5. the summary over both controllers and the plot
    plot = tmp_path / "report.png"
    capsys.readouterr()
    assert (
        cli("report", str(tmp_path / "fly_snn"), str(tmp_path / "fly_pid"), "--json", "--plot", str(plot))
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert (summary["runs"], summary["failed"]) == (2, 0)
    assert set(summary["axes"]) == {"x", "y", "z"}
    assert set(summary["controllers"]) == {"snn", "pid"}
    for controller in ("snn", "pid"):
        x = summary["controllers"][controller]["axes"]["x"]
        assert x["rise_s"] is not None and math.isfinite(x["rise_s"]), f"{controller}: no step measured"
        assert x["rms_hold_m"] is not None and x["rms_hold_m"] < 0.2
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 20_000

    figures = {c: summary["controllers"][c]["axes"] for c in ("snn", "pid")}
    with capsys.disabled():  # the measured figures, for whoever reads the test log
        print(json.dumps({"timings_s": timings, "airborne_snn_share": snn_share, "figures": figures}))
