"""The patch in a real crazyflie-firmware 2026.08 tree (optional: needs CF_FIRMWARE_DIR).

- CF_FIRMWARE_DIR=<checkout>: apply to a copy of the checkout and run `make snn_teensy_defconfig`; the
  configuration must enable the driver and force it on.
- also CF_FIRMWARE_BUILD=1 (and the checkout's submodules, arm-none-eabi-gcc): build the firmware with
  -Werror and check that the controller really calls the hook (the trap: Kconfig symbols are visible
  only through autoconf.h, so a missing include silently compiles the hook out).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PATCH = REPO / "cf_firmware_patch" / "crazyflie-firmware-2026.08.patch"


@pytest.fixture(scope="module")
def patched_tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    checkout = os.environ.get("CF_FIRMWARE_DIR")
    if not checkout:
        pytest.skip("set CF_FIRMWARE_DIR to a crazyflie-firmware 2026.08 checkout")
    tree = tmp_path_factory.mktemp("cf-firmware") / "crazyflie-firmware"
    shutil.copytree(checkout, tree, symlinks=True, ignore=shutil.ignore_patterns("build"))
    result = subprocess.run(["git", "-C", str(tree), "apply", str(PATCH)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return tree


def test_defconfig_enables_and_forces_the_deck(patched_tree: Path) -> None:
    result = subprocess.run(
        ["make", "snn_teensy_defconfig"], cwd=patched_tree, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout + result.stderr
    config = (patched_tree / "build/.config").read_text()
    for line in (
        "CONFIG_PLATFORM_CF2=y",
        "CONFIG_DECK_SNN_TEENSY=y",
        "CONFIG_DECK_SNN_TEENSY_UART1=y",
        "CONFIG_DECK_SNN_TEENSY_BAUDRATE=460800",
        'CONFIG_DECK_FORCE="bcTeensy"',
    ):
        assert line in config.splitlines(), line


@pytest.mark.slow
def test_firmware_builds_and_calls_the_hook(patched_tree: Path) -> None:
    if os.environ.get("CF_FIRMWARE_BUILD") != "1":
        pytest.skip("set CF_FIRMWARE_BUILD=1 to build the firmware (minutes)")
    if not (patched_tree / "vendor/FreeRTOS/include").is_dir():
        pytest.skip("the checkout has no submodules (git submodule update --init --recursive)")
    subprocess.run(["make", "snn_teensy_defconfig"], cwd=patched_tree, capture_output=True, check=True)
    jobs = str(os.cpu_count() or 1)
    result = subprocess.run(
        ["make", "-j", jobs], cwd=patched_tree, capture_output=True, text=True, timeout=1800
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    symbols = subprocess.run(
        ["arm-none-eabi-nm", str(patched_tree / "build/src/modules/src/controller/controller_pid.o")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "U snnRateHookApply" in symbols
    assert (patched_tree / "build/cf2.bin").stat().st_size > 100_000
