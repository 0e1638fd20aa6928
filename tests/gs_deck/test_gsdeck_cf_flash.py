"""``groundstation cf flash`` through cflib's real bootloader code against a simulated CF2 bootloader
(``gsdeck_sim_bootloader``): a complete flash, a link cut mid-flash, and files refused up front."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from gsdeck_sim_bootloader import STM32, SimBootloaderDevice, serve, stop_serving

from groundstation.cli import main
from groundstation.crazyflie.flash import CfFlashError, inspect_image


@pytest.fixture
def devices():
    served: dict[int, SimBootloaderDevice] = {}
    serve(served)
    yield served
    stop_serving()


def firmware_image(tmp_path, n_bytes: int = 40_000):
    data = np.random.default_rng(1).integers(0, 256, n_bytes, dtype=np.uint8).tobytes()
    path = tmp_path / "cf2.bin"
    path.write_bytes(data)
    return path, data


def test_flash_writes_the_image_and_restarts_the_firmware(devices, tmp_path, capsys):
    devices[0] = device = SimBootloaderDevice()
    path, data = firmware_image(tmp_path)
    assert main(["cf", "flash", str(path), "--uri", "simboot://0"]) == 0
    out = capsys.readouterr()
    assert "flashed" in out.out and "100 %" in out.err
    assert device.firmware(STM32, len(data)) == data
    assert device.firmware(STM32)[40 * 1024 : 41 * 1024] == b"\xff" * 1024  # nothing past the last page
    assert device.mode == "firmware" and device.boots == 1
    assert device.writes == 4  # 40 pages in buffers of 10


def test_a_link_cut_mid_flash_is_an_error_and_nothing_claims_success(devices, tmp_path, capsys):
    devices[0] = device = SimBootloaderDevice(cut_after_writes=2)
    path, data = firmware_image(tmp_path)
    assert main(["cf", "flash", str(path), "--uri", "simboot://0"]) == 2
    out = capsys.readouterr()
    assert "flashed" not in out.out
    assert "failed at" in out.err and "stays in its bootloader" in out.err and "flash it again" in out.err
    assert device.mode == "bootloader" and device.boots == 0  # the half-written firmware never started
    assert device.firmware(STM32, 20 * 1024) == data[: 20 * 1024]  # the acknowledged part, and no more
    assert device.firmware(STM32)[20 * 1024 : 21 * 1024] == b"\xff" * 1024


def test_no_bootloader_answer_writes_nothing(devices, tmp_path, capsys):
    devices[0] = device = SimBootloaderDevice()
    device.cut = True  # the Crazyflie is off
    path, _ = firmware_image(tmp_path, 3000)
    assert main(["cf", "flash", str(path), "--uri", "simboot://0"]) == 2
    assert "Nothing was written" in capsys.readouterr().err
    assert device.writes == 0


def test_files_are_checked_before_the_crazyflie_is_touched(tmp_path):
    (tmp_path / "empty.bin").write_bytes(b"")
    with pytest.raises(CfFlashError, match="not an STM32 firmware image"):
        inspect_image(tmp_path / "empty.bin")
    (tmp_path / "fw.hex").write_text(":00000001FF\n")
    with pytest.raises(CfFlashError, match="expected the firmware as .bin"):
        inspect_image(tmp_path / "fw.hex")
    with pytest.raises(CfFlashError, match="cannot read"):
        inspect_image(tmp_path / "missing.bin")
    bundle = io.BytesIO()
    with zipfile.ZipFile(bundle, "w") as z:
        files = {
            "cf2.bin": {"platform": "cf2", "target": "stm32", "type": "fw", "release": "x"},
            "deck.bin": {"platform": "deck", "target": "bcAI:gap8", "type": "fw", "release": "x"},
        }
        z.writestr("manifest.json", json.dumps({"version": 2, "files": files}))
        z.writestr("cf2.bin", b"\x00" * 100)
        z.writestr("deck.bin", b"\x00" * 100)
    (tmp_path / "release.zip").write_bytes(bundle.getvalue())
    assert inspect_image(tmp_path / "release.zip").targets == (("cf2", "stm32"),)
    (tmp_path / "bad.zip").write_bytes(b"PK\x05\x06" + b"\x00" * 18)
    with pytest.raises(CfFlashError, match="not a Crazyflie release zip"):
        inspect_image(tmp_path / "bad.zip")
