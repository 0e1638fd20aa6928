"""Fixtures of the firmware-patch tests: the host builds of cf_firmware_patch, made once per session."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

PATCH_DIR = Path(__file__).resolve().parents[2] / "cf_firmware_patch"


@pytest.fixture(scope="session")
def patch_dir() -> Path:
    return PATCH_DIR


@pytest.fixture(scope="session")
def host_build(patch_dir: Path) -> Path:
    """cf_firmware_patch/build with libsnnlink.so and the driver test binary built."""
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.fail("no C compiler: install gcc (scripts/setup.sh does)")
    targets = ["host", "build/test_deck_driver_uart1"]
    result = subprocess.run(["make", "-s", "-C", str(patch_dir), *targets], capture_output=True, text=True)
    assert result.returncode == 0, f"make {' '.join(targets)} failed:\n{result.stdout}\n{result.stderr}"
    return patch_dir / "build"
