"""The data commands through ``groundstation.cli.main``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from groundstation.cli import build_parser, main
from training.data.usdlog import fixed_frequency_event, write_usdlog

CHANNELS = ["gyro.x", "gyro.y", "gyro.z", "controller.rollRate", "controller.pitchRate", "controller.yawRate"]


def _log(path, n=600):
    event = fixed_frequency_event([(name, "f") for name in CHANNELS])
    rng = np.random.default_rng(0)
    columns = {"timestamp_us": np.arange(n, dtype=np.int64) * 2000}
    columns.update({name: rng.normal(0, 5, n).astype(np.float32) for name in CHANNELS})
    write_usdlog(path, [event], {"fixedFrequency": columns})
    return path


@pytest.fixture
def logs(tmp_path):
    folder = tmp_path / "card"
    folder.mkdir()
    good = _log(folder / "log00")
    empty = folder / "log01"
    empty.write_bytes(b"")
    flipped = _log(folder / "log02")
    data = bytearray(flipped.read_bytes())
    data[-20] ^= 0x40
    flipped.write_bytes(bytes(data))
    truncated = _log(folder / "log03")
    truncated.write_bytes(truncated.read_bytes()[:-11])
    return good, empty, flipped, truncated


def _commands_registered():
    return "import-usd" in build_parser().format_help()


pytestmark = pytest.mark.skipif(not _commands_registered(), reason="data_cmds not in COMMAND_MODULES yet")


def test_import_continues_past_bad_logs_and_fails_overall(logs, tmp_path, capsys):
    good, empty, flipped, truncated = logs
    code = main(
        ["import-usd", str(good), str(empty), str(flipped), str(truncated), "--out", str(tmp_path / "out")]
    )
    out, err = capsys.readouterr()
    assert code == 1
    assert "log01: empty file" in err and "log02: CRC32 mismatch" in err and "2 of 4 logs failed" in err
    assert "warning:" in err and "log03: truncated" in err
    assert (tmp_path / "out/card-log00/manifest.json").is_file()
    assert (tmp_path / "out/card-log03/manifest.json").is_file()
    assert not (tmp_path / "out/card-log02").exists()
    assert "Traceback" not in err


def test_import_no_strict_takes_the_crc_failure(logs, tmp_path, capsys):
    _, _, flipped, _ = logs
    assert main(["import-usd", str(flipped), "--out", str(tmp_path / "out"), "--no-strict"]) == 0
    assert "CRC32 mismatch" in capsys.readouterr().err


def test_dataset_info_repair_and_synth(tmp_path, capsys):
    assert (
        main(
            [
                "dataset",
                "synth",
                "--out",
                str(tmp_path / "s"),
                "--seed",
                "5",
                "--flights",
                "2",
                "--duration",
                "3",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["dataset", "info", str(tmp_path / "s/flight_001"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n_samples"] == 1500 and info["rate_hz"] == 500.0 and info["source"]["kind"] == "synthetic"
    assert main(["dataset", "repair", str(tmp_path / "s/flight_001"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["changed"] is False
    assert main(["dataset", "info", str(tmp_path / "nothing")]) == 2
    assert "not a dataset directory" in capsys.readouterr().err


def test_pid_check_json(tmp_path, capsys):
    main(["dataset", "synth", "--out", str(tmp_path / "s"), "--flights", "1", "--duration", "3"])
    capsys.readouterr()
    assert main(["pid-check", str(tmp_path / "s/flight_000"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 9 and all(r["frac_exact"] == 1.0 for r in rows)


@pytest.mark.shared_data
def test_pid_check_real_logs_table(shared_data, capsys):
    root = shared_data / "crazyflie-suite"
    code = main(["pid-check", str(root / "pid_flown/log03"), str(root / "pid_flown/log09")])
    out, err = capsys.readouterr()
    assert code == 1 and "log09: empty file" in err
    assert out.count("pid_flown/log03") == 9 and "100.00%" in out
