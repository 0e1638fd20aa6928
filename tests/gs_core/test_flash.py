"""Deck flashing: HEX validation, finding the bootloader, and the tool, with a stand-in on PATH."""

from __future__ import annotations

import os
import stat
import sys

import pytest

from groundstation.cli import main
from groundstation.deck import flash as flashing
from groundstation.deck.flash import (
    BOOTLOADER_PID,
    FLASH_BASE,
    SERIAL_PID,
    TEENSY_VID,
    FlashError,
    UsbDevice,
    flash,
    validate_hex,
    wait_for_bootloader,
)


def _record(kind: int, address: int, data: bytes) -> str:
    raw = bytes([len(data), address >> 8, address & 0xFF, kind]) + data
    return ":" + (raw + bytes([(-sum(raw)) & 0xFF])).hex().upper()


def _hex_file(tmp_path, base=FLASH_BASE, size=3000, name="deck.hex", end=True):
    lines, segment = [], None
    for offset in range(0, size, 16):
        address = base + offset
        if address >> 16 != segment:
            segment = address >> 16
            lines.append(_record(0x04, 0, segment.to_bytes(2, "big")))
        lines.append(_record(0x00, address & 0xFFFF, bytes((offset + i) & 0xFF for i in range(16))))
    if end:
        lines.append(_record(0x01, 0, b""))
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


STAND_IN = """#!{python}
import os, sys, time
with open(os.environ["FAKE_TEENSY_LOG"], "a") as log:
    log.write(" ".join(sys.argv[1:]) + "\\n")
if "-b" in sys.argv:
    sys.exit(0)
sys.stdout.write("Teensy Loader, Command Line, Version 2.2\\nRead deck.hex: 3008 bytes\\nProgramming")
for _ in range(int(os.environ.get("FAKE_TEENSY_DOTS", "3"))):
    sys.stdout.write("."); sys.stdout.flush(); time.sleep(0.01)
if os.environ.get("FAKE_TEENSY_HANG"):
    time.sleep(30)
code = int(os.environ.get("FAKE_TEENSY_EXIT", "0"))
sys.stdout.write("\\nBooting\\n" if code == 0 else "\\nerror writing to Teensy\\n")
sys.exit(code)
"""


@pytest.fixture
def stand_in(tmp_path, monkeypatch):
    """A teensy_loader_cli on PATH that logs its arguments and prints dots like the real one."""
    folder = tmp_path / "bin"
    folder.mkdir()
    tool = folder / "teensy_loader_cli"
    tool.write_text(STAND_IN.format(python=sys.executable))
    tool.chmod(tool.stat().st_mode | stat.S_IXUSR)
    log = tmp_path / "calls.log"
    monkeypatch.setenv("PATH", f"{folder}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("FAKE_TEENSY_LOG", str(log))
    return log


BOOTLOADER = [UsbDevice(0x1D6B, 0x0002, "hub"), UsbDevice(TEENSY_VID, BOOTLOADER_PID, "bus 1 address 7")]


def test_a_good_image_is_flashed_with_progress(tmp_path, stand_in):
    path = _hex_file(tmp_path)
    events = []
    image = flash(path, timeout_s=2.0, progress=events.append, list_devices=lambda: BOOTLOADER)
    assert image.start == FLASH_BASE and image.data_bytes == 3008 and image.blocks == 3
    assert stand_in.read_text().split() == ["--mcu=TEENSY40", "-w", "-v", str(path)]
    assert [e.kind for e in events][0] == "started" and events[-1].kind == "finished"
    fractions = [e.fraction for e in events if e.kind == "progress" and e.fraction]
    assert fractions and fractions[-1] == 1.0


def test_a_running_teensy_is_asked_to_reboot_into_its_bootloader(tmp_path, stand_in):
    listings = iter([[UsbDevice(TEENSY_VID, SERIAL_PID)], [UsbDevice(TEENSY_VID, SERIAL_PID)], BOOTLOADER])
    requests = []
    flash(
        _hex_file(tmp_path),
        timeout_s=5.0,
        list_devices=lambda: next(listings),
        request_bootloader=lambda: requests.append("reboot"),
    )
    assert requests == ["reboot"]
    _, asked = wait_for_bootloader(lambda: BOOTLOADER, None, 1.0)
    assert not asked


def test_the_soft_reboot_of_the_tool_is_the_default_request(tmp_path, stand_in):
    listings = iter([[UsbDevice(TEENSY_VID, SERIAL_PID)], BOOTLOADER])
    flash(_hex_file(tmp_path), timeout_s=5.0, list_devices=lambda: next(listings))
    calls = stand_in.read_text().splitlines()
    assert calls[0] == "--mcu=TEENSY40 -s -b" and calls[1].startswith("--mcu=TEENSY40 -w -v")


def test_no_board_times_out_without_calling_the_tool(tmp_path, stand_in):
    started = []
    with pytest.raises(
        FlashError, match=r"no Teensy bootloader \(16C0:0478\) within 0.3 s: no Teensy on USB"
    ):
        flash(_hex_file(tmp_path), timeout_s=0.3, list_devices=lambda: [], progress=started.append)
    assert not stand_in.exists()
    assert started[-1].kind == "failed"
    with pytest.raises(FlashError, match="did not reboot"):
        wait_for_bootloader(lambda: [UsbDevice(TEENSY_VID, SERIAL_PID)], lambda: None, 0.2, poll_s=0.05)


def test_a_missing_tool_is_named(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(FlashError, match="teensy_loader_cli is not installed: sudo apt-get install"):
        flash(_hex_file(tmp_path), list_devices=lambda: BOOTLOADER)


def test_tool_failure_and_hang_are_reported(tmp_path, stand_in, monkeypatch):
    monkeypatch.setenv("FAKE_TEENSY_EXIT", "1")
    with pytest.raises(FlashError, match=r"failed \(exit 1\): error writing to Teensy"):
        flash(_hex_file(tmp_path), timeout_s=1.0, list_devices=lambda: BOOTLOADER)
    monkeypatch.setenv("FAKE_TEENSY_EXIT", "0")
    monkeypatch.setenv("FAKE_TEENSY_HANG", "1")
    monkeypatch.setattr(flashing, "_run_tool", _short_timeout(flashing._run_tool))
    with pytest.raises(FlashError, match="did not finish"):
        flash(_hex_file(tmp_path), timeout_s=1.0, list_devices=lambda: BOOTLOADER)


def _short_timeout(run_tool):
    return lambda command, blocks, _timeout, progress: run_tool(command, blocks, 1.0, progress)


def test_bad_images_are_refused_before_any_usb_access(tmp_path):
    with pytest.raises(FlashError, match="does not exist"):
        validate_hex(tmp_path / "none.hex")
    with pytest.raises(FlashError, match="outside the Teensy 4.0's flash"):
        validate_hex(_hex_file(tmp_path, base=0x20000000, name="ram.hex"))
    with pytest.raises(FlashError, match="no end-of-file record"):
        validate_hex(_hex_file(tmp_path, end=False, name="cut.hex"))
    with pytest.raises(FlashError, match="outside"):
        validate_hex(_hex_file(tmp_path, base=FLASH_BASE + 2031616 - 32, size=64, name="big.hex"))
    corrupt = _hex_file(tmp_path, name="corrupt.hex")
    lines = corrupt.read_text().splitlines()
    lines[3] = lines[3][:-2] + ("00" if lines[3][-2:] != "00" else "01")
    corrupt.write_text("\n".join(lines))
    with pytest.raises(FlashError, match="corrupt.hex line 4: checksum mismatch"):
        validate_hex(corrupt)
    text = tmp_path / "text.hex"
    text.write_text("hello\n")
    with pytest.raises(FlashError, match="line 1: not an Intel HEX record"):
        validate_hex(text)


def test_usb_devices_are_read_from_sysfs_when_needed(tmp_path):
    for name, vendor, product in (("1-1", "16c0", "0478"), ("1-2", "1d6b", "0002")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "idVendor").write_text(vendor + "\n")
        (tmp_path / name / "idProduct").write_text(product + "\n")
    (tmp_path / "usb1-port1").mkdir()  # interfaces and ports have no ids
    devices = flashing._sysfs_devices(tmp_path)
    assert [(d.vendor, d.product) for d in devices] == [(0x16C0, 0x0478), (0x1D6B, 0x0002)]
    assert isinstance(flashing.list_usb_devices(), list)


def test_cli_flash_firmware_reports_errors_in_one_line(tmp_path, capsys):
    assert main(["deck", "flash-firmware", str(tmp_path / "none.hex")]) == 2
    assert "error: firmware file" in capsys.readouterr().err
