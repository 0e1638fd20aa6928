"""cf_firmware_patch/usd/config.txt follows the usddeck config format of crazyflie-firmware 2026.08 and
logs everything training needs at 500 Hz."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
# Stock firmware log variables the config uses (checked against the authors' TOC when it is present).
STOCK = {"gyro.x", "gyro.y", "gyro.z", "controller.rollRate", "controller.pitchRate", "controller.yawRate",
         "controller.actuatorThrust"} | {
    f"pid_rate.{axis}_out{term}" for axis in ("roll", "pitch", "yaw") for term in "PID"
}  # fmt: skip


def usddeck_lines(text: str) -> list[str]:
    """What usddeck.c's f_gets_without_comments yields: whitespace stripped, '#' comments dropped,
    comment-only lines skipped; each line must fit its 32-byte buffer."""
    out = []
    for raw in text.split("\n"):
        if raw.strip().startswith("#"):
            continue
        line = re.sub(r"\s", "", raw.split("#", 1)[0])
        assert len(line) <= 31, f"config.txt line {raw!r} is longer than usddeck's 31 characters"
        out.append(line)
    while out and out[-1] == "":
        out.pop()
    return out


@pytest.fixture(scope="module")
def config() -> dict:
    lines = usddeck_lines((REPO / "cf_firmware_patch/usd/config.txt").read_text())
    assert lines[0] == "1", "config version must be 1"
    assert lines[4] == "on:fixedFrequency"
    variables = [v for v in lines[7:] if len(v) > 3]
    return {
        "buffer": int(lines[1]),
        "filename": lines[2],
        "on_startup": int(lines[3]),
        "frequency": int(lines[5]),
        "mode": int(lines[6]),
        "variables": variables,
    }


def test_header_fields(config: dict) -> None:
    assert 1024 <= config["buffer"] <= 16384
    assert 1 <= len(config["filename"]) <= 10  # usddeck appends two digits to a 12-character buffer
    assert config["on_startup"] in (0, 1)
    assert config["frequency"] == 500 and config["mode"] == 1  # every attitude period, synchronous


def test_variables_are_known_and_cover_training(config: dict) -> None:
    declared = yaml.safe_load((REPO / "cf_firmware_patch/variables.yaml").read_text())["variables"]
    patch_logs = {f"{v['group']}.{v['name']}" for v in declared if v["kind"] == "log"}
    variables = config["variables"]
    assert len(variables) == len(set(variables))
    unknown = [v for v in variables if v not in patch_logs | STOCK]
    assert not unknown, f"not a log variable of the patched firmware: {unknown}"
    needed = {
        "gyro.x",
        "gyro.y",
        "gyro.z",
        "controller.rollRate",
        "controller.pitchRate",
        "controller.yawRate",
    }
    needed |= {f"pid_rate.{a}_out{t}" for a in ("roll", "pitch", "yaw") for t in "PID"}
    needed |= {f"snn_pid.{a}rate_{t}" for a in ("roll", "pitch", "yaw") for t in "pid"}
    assert needed <= set(variables)


def test_variable_count_fits_the_patched_usddeck_limit(config: dict) -> None:
    hunk = (REPO / "cf_firmware_patch/firmware_hunks/deck_drivers_src_usddeck.c.diff").read_text()
    limit = int(re.search(r"^\+#define MAX_USD_LOG_VARIABLES_PER_EVENT\s+\((\d+)\)", hunk, re.M).group(1))
    assert 20 < len(config["variables"]) <= limit


def test_stock_names_exist_in_the_flown_firmware(config: dict, shared_data: Path) -> None:
    import json

    toc = json.loads((shared_data / "crazyflie-suite/toc_cache/91B1FCA8.json").read_text())
    for name in sorted(set(config["variables"]) & STOCK):
        group, var = name.split(".")
        assert var in toc.get(group, {}), name
