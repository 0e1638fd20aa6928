"""The µSD card: config.txt, usd.logging, usdlog v2 files with the CRC trailer at 500 Hz."""

from __future__ import annotations

import numpy as np
import pytest

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.firmware.usd import parse_config
from neurocf_common.errors import UserFacingError
from training.data.usdlog import read_usdlog

CONFIG = """1            # version
4096         # buffer size
log          # file name
0            # enable on startup
on:fixedFrequency
500          # frequency
1            # mode
gyro.x
gyro.y
gyro.z
controller.rollRate
pid_rate.roll_outP
pid_rate.roll_outI
motor.m1
no.such
"""


def test_config_parses_the_firmware_format():
    cfg = parse_config(CONFIG)
    assert (cfg.version if hasattr(cfg, "version") else 1, cfg.filename, cfg.frequency_hz, cfg.mode) == (
        1,
        "log",
        500,
        1,
    )
    assert cfg.variables[:3] == ("gyro.x", "gyro.y", "gyro.z")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("2\n4096\nlog\n0\n", "version must be 1"),
        ("1\nbig\n", "buffer size must be an integer"),
        ("1\n", "ends before"),
    ],
)
def test_bad_config_says_what_is_wrong(text, words):
    with pytest.raises(UserFacingError, match=words):
        parse_config(text, "card/config.txt")


def test_logging_writes_a_readable_usdlog_at_500_hz(tmp_path):
    (tmp_path / "config.txt").write_text(CONFIG)
    cf = SimCrazyflie(SimConfig(usd_dir=tmp_path), seed=2)
    assert cf.variables.find_param("usd.canLog").get() == 1
    assert any("Unknown log variable no.such" in line for line in cf.console_lines())
    cf.advance(0.5)
    cf.hl_takeoff(0.5, 1.0)
    cf.variables.find_param("usd.logging").set(1)
    cf.advance(2.0)
    cf.variables.find_param("usd.logging").set(0)
    cf.variables.find_param("usd.logging").set(1)  # a second file
    cf.advance(0.2)
    cf.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.txt", "log00", "log01"]
    log = read_usdlog(tmp_path / "log00")  # strict: the CRC trailer must match
    data = log.event("fixedFrequency")
    assert set(data) >= {"timestamp_us", "gyro.x", "pid_rate.roll_outP", "motor.m1"}
    dt = np.diff(data["timestamp_us"])
    assert len(data["gyro.x"]) == 1000 and np.all(dt == 2000)
    assert np.abs(data["gyro.x"]).max() > 0.0 and data["motor.m1"].max() > 0


def test_missing_config_means_no_logging(tmp_path):
    cf = SimCrazyflie(SimConfig(usd_dir=tmp_path))
    assert cf.variables.find_param("usd.canLog").get() == 0
    cf.variables.find_param("usd.logging").set(1)
    cf.advance(0.1)
    assert list(tmp_path.iterdir()) == []
    assert any("config.txt" in line for line in cf.console_lines())
