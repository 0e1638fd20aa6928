"""Flashing the deck's firmware onto its Teensy 4.0 with ``teensy_loader_cli``.

Steps, each with its own clear failure:

1. Validate the Intel HEX file: every line ``:LLAAAATT<data>CC`` with ``CC`` making the byte sum of the
   line 0 mod 256; record types 00 data, 01 end (required, last), 02/04 segment and linear base
   addresses, 03/05 start addresses; every data byte inside the Teensy 4.0's flash
   ``[0x60000000, 0x60000000 + 2031616)``.
2. Find the tool on PATH.
3. Find the board: the HalfKay bootloader (USB 16C0:0478) is ready to flash. A running Teensy
   (16C0:0483, the deck's USB serial) is asked to reboot into the bootloader (the deck client's command
   when given, else ``teensy_loader_cli -s``'s soft reboot). The bootloader must appear within the
   timeout: ``-w`` alone would wait forever.
4. Run ``teensy_loader_cli --mcu=TEENSY40 -w -v FILE.hex``; its verbose output prints one dot per 1 KiB
   block written, which gives the progress fraction ``dots / ceil(image bytes / 1024)``.

USB devices are listed by ``list_usb_devices`` (pyusb, or ``/sys/bus/usb/devices`` where pyusb has no
backend); callers and tests may pass their own lister.
"""

from __future__ import annotations

import math
import queue
import shutil
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressCallback, ProgressEvent, ignore_progress

TOOL = "teensy_loader_cli"
MCU = "TEENSY40"
FLASH_BASE = 0x60000000
FLASH_SIZE = 2031616
BLOCK_SIZE = 1024
TEENSY_VID = 0x16C0
BOOTLOADER_PID = 0x0478
SERIAL_PID = 0x0483
SYS_USB = Path("/sys/bus/usb/devices")


class FlashError(UserFacingError):
    """The firmware could not be flashed; the message says what to do."""


@dataclass(frozen=True)
class UsbDevice:
    vendor: int
    product: int
    where: str = ""


@dataclass(frozen=True)
class HexImage:
    path: Path
    start: int
    end: int  # one past the last data byte
    data_bytes: int

    @property
    def blocks(self) -> int:
        return max(1, math.ceil((self.end - self.start) / BLOCK_SIZE))


def validate_hex(path: Path, base: int = FLASH_BASE, size: int = FLASH_SIZE) -> HexImage:
    """Parse and check ``path`` (see the module docstring); raises FlashError naming the line."""
    try:
        text = path.read_text(encoding="ascii")
    except FileNotFoundError as exc:
        raise FlashError(
            f"firmware file {path} does not exist (build it with the deck firmware's make)"
        ) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise FlashError(f"cannot read {path} as an Intel HEX text file: {exc}") from exc
    upper = 0
    low, high, count, ended = None, None, 0, False
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line:
            continue
        if ended:
            raise FlashError(f"{path} line {number}: data after the end-of-file record")
        if not line.startswith(":") or len(line) < 11 or len(line) % 2 == 0:
            raise FlashError(f"{path} line {number}: not an Intel HEX record")
        try:
            raw = bytes.fromhex(line[1:])
        except ValueError as exc:
            raise FlashError(f"{path} line {number}: not hexadecimal") from exc
        length, address, kind, data = raw[0], int.from_bytes(raw[1:3], "big"), raw[3], raw[4:-1]
        if len(data) != length:
            raise FlashError(f"{path} line {number}: says {length} data bytes, holds {len(data)}")
        if sum(raw) & 0xFF:
            raise FlashError(f"{path} line {number}: checksum mismatch (the file is corrupt)")
        if kind == 0x00:
            first = upper + address
            last = first + length
            if first < base or last > base + size:
                raise FlashError(
                    f"{path} line {number}: data at 0x{first:08X} is outside the Teensy 4.0's flash"
                    f" 0x{base:08X}-0x{base + size:08X} (built for another board?)"
                )
            low = first if low is None else min(low, first)
            high = last if high is None else max(high, last)
            count += length
        elif kind == 0x01:
            ended = True
        elif kind == 0x02:
            upper = int.from_bytes(data, "big") << 4
        elif kind == 0x04:
            upper = int.from_bytes(data, "big") << 16
        elif kind not in (0x03, 0x05):
            raise FlashError(f"{path} line {number}: unknown record type {kind:02X}")
    if not ended:
        raise FlashError(f"{path}: no end-of-file record (the file is truncated)")
    if low is None:
        raise FlashError(f"{path}: holds no data")
    return HexImage(path, low, high, count)


def list_usb_devices() -> list[UsbDevice]:
    """USB devices by vendor and product id: via pyusb, else from sysfs."""
    try:
        import usb.core

        return [
            UsbDevice(d.idVendor, d.idProduct, f"bus {d.bus} address {d.address}")
            for d in usb.core.find(find_all=True)
        ]
    except Exception:  # noqa: BLE001 - no pyusb backend (libusb) or no permission: sysfs still lists
        return _sysfs_devices(SYS_USB)


def _sysfs_devices(root: Path) -> list[UsbDevice]:
    devices = []
    for entry in sorted(root.glob("*")) if root.is_dir() else []:
        try:
            vendor = int((entry / "idVendor").read_text().strip(), 16)
            product = int((entry / "idProduct").read_text().strip(), 16)
        except (OSError, ValueError):
            continue
        devices.append(UsbDevice(vendor, product, str(entry)))
    return devices


def _teensy(devices: list[UsbDevice], product: int) -> UsbDevice | None:
    return next((d for d in devices if d.vendor == TEENSY_VID and d.product == product), None)


def wait_for_bootloader(
    list_devices: Callable[[], list[UsbDevice]],
    request_bootloader: Callable[[], None] | None,
    timeout_s: float,
    poll_s: float = 0.2,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> tuple[UsbDevice, bool]:
    """The bootloader device, and whether a running Teensy was asked to reboot into it."""
    deadline = clock() + timeout_s
    asked = False
    while True:
        devices = list_devices()
        bootloader = _teensy(devices, BOOTLOADER_PID)
        if bootloader is not None:
            return bootloader, asked
        if not asked and _teensy(devices, SERIAL_PID) is not None and request_bootloader is not None:
            request_bootloader()
            asked = True
        if clock() >= deadline:
            running = _teensy(devices, SERIAL_PID) is not None
            hint = (
                "a running Teensy (16C0:0483) did not reboot into its bootloader; press the Teensy's button"
                if running
                else "no Teensy on USB: connect the deck's Teensy 4.0 and press its button"
            )
            raise FlashError(f"no Teensy bootloader (16C0:0478) within {timeout_s:g} s: {hint}")
        sleep(poll_s)


def soft_reboot_request(tool: str) -> Callable[[], None]:
    """Ask a running Teensy to enter its bootloader with the tool's soft reboot (``-s -b``, no file)."""

    def request() -> None:
        try:
            subprocess.run([tool, f"--mcu={MCU}", "-s", "-b"], capture_output=True, timeout=5, check=False)
        except (OSError, subprocess.TimeoutExpired):
            pass  # the bootloader then simply does not appear, which wait_for_bootloader reports

    return request


def flash(
    hex_path: Path,
    timeout_s: float = 20.0,
    progress: ProgressCallback = ignore_progress,
    list_devices: Callable[[], list[UsbDevice]] = list_usb_devices,
    request_bootloader: Callable[[], None] | None = None,
    tool: str | None = None,
) -> HexImage:
    """Validate, find the board and flash; returns the image written. Raises FlashError."""
    image = validate_hex(hex_path)
    tool_path = tool or shutil.which(TOOL)
    if tool_path is None:
        raise FlashError(f"{TOOL} is not installed: sudo apt-get install teensy-loader-cli")
    progress(
        ProgressEvent(
            "started", "flash", 0.0, f"{hex_path.name}: {image.data_bytes} bytes, {image.blocks} blocks"
        )
    )
    request = request_bootloader if request_bootloader is not None else soft_reboot_request(tool_path)
    try:
        device, asked = wait_for_bootloader(list_devices, request, timeout_s)
    except FlashError as exc:
        progress(ProgressEvent("failed", "flash", None, str(exc)))
        raise
    progress(
        ProgressEvent(
            "progress",
            "flash",
            0.0,
            f"bootloader found ({device.where or 'USB'})" + (" after a reboot request" if asked else ""),
        )
    )
    command = [tool_path, f"--mcu={MCU}", "-w", "-v", str(hex_path)]
    output, dots = _run_tool(command, image.blocks, timeout_s + 60.0, progress)
    if output[0] != 0:
        last = output[1].strip().splitlines()[-1] if output[1].strip() else "no output"
        message = f"{TOOL} failed (exit {output[0]}): {last}"
        progress(ProgressEvent("failed", "flash", None, message))
        raise FlashError(message)
    progress(ProgressEvent("finished", "flash", 1.0, f"flashed {hex_path.name} ({dots} blocks written)"))
    return image


def _run_tool(
    command: list[str], blocks: int, timeout_s: float, progress: ProgressCallback
) -> tuple[tuple[int, str], int]:
    """Run the tool, reporting a progress event per 16 dots; killed when it outlasts ``timeout_s``."""
    try:
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=0
        )
    except OSError as exc:
        raise FlashError(f"cannot run {command[0]}: {exc.strerror}") from exc
    chunks: queue.Queue[str] = queue.Queue()

    def read() -> None:  # a thread, so a silent tool cannot block the timeout below
        assert process.stdout is not None
        while chunk := process.stdout.read(1):
            chunks.put(chunk)
        chunks.put("")

    threading.Thread(target=read, name="teensy-loader-output", daemon=True).start()
    deadline = time.monotonic() + timeout_s
    text, dots = [], 0
    while True:
        try:
            char = chunks.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            process.kill()
            process.wait()
            raise FlashError(
                f"{command[0]} did not finish within {timeout_s:g} s (board unplugged?)"
            ) from None
        if not char:
            break
        text.append(char)
        if char == ".":
            dots += 1
            if dots % 16 == 0 or dots == blocks:
                progress(
                    ProgressEvent("progress", "flash", min(1.0, dots / blocks), f"{dots} of {blocks} blocks")
                )
    return (process.wait(), "".join(text)), dots
