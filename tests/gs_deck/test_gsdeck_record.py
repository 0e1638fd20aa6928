"""``groundstation record`` against simulated Crazyflies through the real cflib (sim://): the monitoring
preset (log blocks), the training preset (the patch's 500 Hz app-channel stream), refusal without the
patch, a link that dies mid-recording, and gap marking of the stream decoding on synthetic packets."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import cflib.crtp
import numpy as np
import pytest

from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.sim_time import RealtimeRunner
from groundstation.cli import main
from groundstation.record.stream import StreamToDataset, stream_channels
from neurocf_common.errors import UserFacingError
from neurocf_common.protocols import appstream, uart
from training.data.dataset import DatasetWriter, open_dataset, repair_dataset
from training.data.flight import require_training_grade


@pytest.fixture
def fleet():
    """sim://0: a stock Crazyflie; sim://1: one with the SNN deck and firmware patch (no deck answers,
    so the patch keeps the stock PID, but its stream runs)."""
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver(SimFleet())
    for index, config in ((0, SimConfig()), (1, SimConfig(teensy_deck=True))):
        sim = SimCrazyflie(config, seed=index)
        fleet.attach(index, sim, runner=RealtimeRunner(sim).start())
    yield fleet
    fleet.close()
    unregister_sim_driver()


def test_monitoring_preset_records_log_blocks(fleet, tmp_path, capsys):
    out = tmp_path / "mon"
    assert (
        main(["record", "--uri", "sim://0", "--out", str(out), "--preset", "monitoring", "--duration", "1.5"])
        == 0
    )
    data = open_dataset(out)
    assert data.source_kind == "logblocks" and not data.synchronous and data.rate_hz == 100.0
    assert data.manifest["ended"]["reason"] == "duration"
    t = data.columns()["timestamp_us"]
    assert 100 <= len(t) <= 200 and np.all(np.diff(t) == 10_000)
    assert {"gyro.x", "controller.rollRate"} <= set(data.columns())
    assert "recorded" in capsys.readouterr().out


def test_training_preset_records_the_500hz_stream_and_switches_it_off(fleet, tmp_path):
    out = tmp_path / "train"
    assert (
        main(["record", "--uri", "sim://1", "--out", str(out), "--preset", "training", "--duration", "1.5"])
        == 0
    )
    data = open_dataset(out)
    assert data.source_kind == "appchannel" and data.synchronous and data.rate_hz == 500.0
    cols = data.columns()
    t = cols["timestamp_us"]
    assert len(t) >= 500 and np.all(t % 2000 == 0)
    assert int(np.diff(t).sum()) == 2000 * (len(t) - 1 + sum(g.missing_samples for g in data.gaps))
    # wire values round-trip: every stored rate is f32(w) / 10 of an int16 w
    for name in ("controller.rollRate", "gyro.x", "gyro.y"):
        wire = uart.rate_to_wire(cols[name])
        assert np.array_equal(uart.rate_from_wire(wire), cols[name])
    assert fleet.sim(1).patch.params.stream == 0  # switched off again at the end
    require_training_grade(data)  # what training accepts


def test_monitoring_data_is_not_training_grade(fleet, tmp_path):
    out = tmp_path / "mon"
    assert (
        main(["record", "--uri", "sim://0", "--out", str(out), "--preset", "monitoring", "--duration", "0.5"])
        == 0
    )
    with pytest.raises(UserFacingError, match="500 Hz"):
        require_training_grade(open_dataset(out))


def test_training_preset_refuses_a_crazyflie_without_the_patch(fleet, tmp_path, capsys):
    out = tmp_path / "refused"
    assert (
        main(["record", "--uri", "sim://0", "--out", str(out), "--preset", "training", "--duration", "1"])
        == 2
    )
    err = capsys.readouterr().err
    assert "snn_ctl.stream" in err and "patch" in err and "--preset monitoring" in err
    assert not out.exists()  # nothing half-made


CLI = "import sys; from groundstation.cli import main; sys.exit(main())"


def when_chunks_written(out, n_bytes: int, action, timeout_s: float = 30.0) -> threading.Thread:
    """Run ``action`` once the recording in ``out`` has ``n_bytes`` of fsynced chunks on disk."""

    def watch() -> None:
        deadline = time.monotonic() + timeout_s
        chunks = out / "samples.chunks"
        while time.monotonic() < deadline:
            if chunks.is_file() and chunks.stat().st_size >= n_bytes:
                action()
                return
            time.sleep(0.02)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


@pytest.mark.parametrize("preset,uri", [("training", "sim://1"), ("monitoring", "sim://0")])
def test_link_lost_mid_recording_leaves_a_closed_dataset_marked_link_lost(
    fleet, tmp_path, capsys, preset, uri
):
    out = tmp_path / preset
    when_chunks_written(out, 2000, fleet.faults(int(uri[-1])).drop_link)
    code = main(["record", "--uri", uri, "--out", str(out), "--preset", preset, "--duration", "30"])
    err = capsys.readouterr().err
    assert code == 1 and "link to" in err and "was lost" in err
    data = open_dataset(out)  # closed, verified: no repair needed
    assert data.manifest["ended"]["reason"] == "link lost" and data.manifest["ended"]["message"]
    assert data.n_samples > 40


def test_a_killed_recording_keeps_every_whole_chunk(tmp_path):
    """kill -9 of the recording process: the unclosed dataset reads back (recover) and repairs."""
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-c", CLI, "record", "--uri", "sim://0", "--out", str(out),
         "--preset", "monitoring", "--duration", "60"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        when_chunks_written(out, 3000, lambda: process.send_signal(signal.SIGKILL)).join(timeout=40)
        assert process.wait(timeout=10) == -signal.SIGKILL
    finally:
        process.kill()
    with pytest.raises(UserFacingError, match="not closed"):
        open_dataset(out)
    recovered = open_dataset(out, recover=True)
    assert recovered.n_samples > 0
    repair_dataset(out)
    assert open_dataset(out).n_samples == recovered.n_samples


def test_stream_decoding_marks_gaps_and_counts_bad_packets(tmp_path):
    writer = DatasetWriter(
        tmp_path / "synthetic",
        {"source_kind": "appchannel", "channels": stream_channels(), "rate_hz": 500.0, "synchronous": True},
    )
    stream = StreamToDataset.new(writer)

    def packet(first: int) -> bytes:
        samples = [
            appstream.make_sample(first + k, (10.0 * (first + k), -5.5, 0.25), (1.0, 2.0, -3.0), True, 0b011)
            for k in range(2)
        ]
        return appstream.encode_packet(first, samples)

    for first in (65530, 65532, 65534, 0, 6):  # wraps at 2^16, then loses samples 2..5
        stream.feed(packet(first & 0xFFFF))
    stream.feed(b"\x00" * 7)  # not a stream packet
    writer.close()
    data = open_dataset(tmp_path / "synthetic")
    t = data.columns()["timestamp_us"]
    assert list(t // 2000) == [65530, 65531, 65532, 65533, 65534, 65535, 65536, 65537, 65542, 65543]
    assert len(data.gaps) == 1 and data.gaps[0].missing_samples == 4 and data.gaps[0].before_sample == 8
    assert (data.gaps[0].t_from_us, data.gaps[0].t_to_us) == (65538 * 2000, 65542 * 2000)
    assert stream.receiver.bad_packets == 1
    cols = data.columns()
    assert cols["gyro.y"][0] == np.float32(-2.0) and cols["controller.pitchRate"][0] == np.float32(-5.5)
    assert list(cols["snn_axes"]) == [3] * 10 and list(cols["armed"]) == [1] * 10
