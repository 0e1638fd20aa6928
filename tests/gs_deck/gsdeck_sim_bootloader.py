"""A simulated Crazyflie 2 for flashing: the nRF51 link-service answers of the firmware and the CF2
bootloader protocol (0x10) as cflib 0.1.34 speaks it (``cflib/bootloader/cloader.py``), behind a cflib
link driver.

The device answers on CRTP port 15 channel 3 (header 0xFF), in the mode it is in:

- firmware: ``[0xFE, 0xFF]`` -> ``[0xFE, 0xFF, address (4 bytes, LSB first)]``; ``[0xFE, 0xF0, 0x00]``
  reboots into the bootloader.
- bootloader: GetInfo ``[t, 0x10]`` -> ``[t, 0x10, page_size, buffer_pages, flash_pages, start_page
  (u16 each), cpuid (12), protocol 0x10, version (u16 major, minor, patch)]``; LoadBuffer ``[t, 0x14,
  page, offset, data]`` (no answer); WriteFlash ``[t, 0x18, buffer_page, flash_page, count]`` ->
  ``[t, 0x18, done, error]``; ReadFlash ``[t, 0x1C, page, offset]`` -> 25 bytes; ``[0xFE, 0xFF]`` ->
  ``[0xFE, 0xFF, 0]`` and ``[0xFE, 0xF0, 0x01]`` starts the firmware.

The driver accepts ``simboot://N`` (the firmware's link) and ``radio://0/0/2M/B1<address>`` of a device it
serves (the bootloader's link, which cflib opens itself after the reset); other URIs go on to cflib's own
drivers. ``cut_after_writes`` makes the link go silent after that many WriteFlash commands. The responder
answers synchronously, so the driver returns "nothing received" at once when its queue is empty instead
of waiting out cflib's timeouts.
"""

from __future__ import annotations

import queue
import re
import struct

import cflib.crtp
from cflib.crtp.crtpdriver import CRTPDriver
from cflib.crtp.crtpstack import CRTPPacket
from cflib.crtp.exceptions import WrongUriType

STM32, NRF51 = 0xFF, 0xFE
GEOMETRY = {STM32: (1024, 10, 1024, 16), NRF51: (1024, 1, 232, 108)}  # page, buffer pages, pages, start


class SimBootloaderDevice:
    def __init__(self, address: int = 0xE7E7E7E7, cut_after_writes: int | None = None) -> None:
        self.address = address
        self.mode = "firmware"
        self.flash = {t: bytearray(b"\xff" * (g[0] * g[2])) for t, g in GEOMETRY.items()}
        self.buffers = {t: bytearray(g[0] * g[1]) for t, g in GEOMETRY.items()}
        self.cut_after_writes = cut_after_writes
        self.writes = 0
        self.boots = 0
        self.cut = False

    def bootloader_uri(self) -> str:
        return f"radio://0/0/2M/B1{self.address:08X}"

    def firmware(self, target: int = STM32, length: int | None = None) -> bytes:
        page_size, _, _, start = GEOMETRY[target]
        image = bytes(self.flash[target][start * page_size :])
        return image[:length] if length is not None else image

    def handle(self, data: bytes) -> list[bytes]:
        """One packet to the device on port 15 channel 3; the answers (an empty list: none)."""
        if self.cut or len(data) < 2:
            return []
        target, command = data[0], data[1]
        if self.mode == "firmware":
            if (target, command) == (NRF51, 0xFF):
                return [bytes([NRF51, 0xFF]) + struct.pack("<I", self.address)]
            if (target, command) == (NRF51, 0xF0) and data[2:3] == b"\x00":
                self.mode = "bootloader"
            return []
        if command == 0x10 and target in GEOMETRY:
            info = struct.pack("<BBHHHH", target, 0x10, *GEOMETRY[target])
            return [info + bytes(range(12)) + bytes([0x10]) + struct.pack("<HBB", 2024, 1, 0)]
        if command == 0x14 and target in GEOMETRY:
            page, offset = struct.unpack_from("=HH", data, 2)
            start = page * GEOMETRY[target][0] + offset
            self.buffers[target][start : start + len(data) - 6] = data[6:]
            return []
        if command == 0x18 and target in GEOMETRY:
            self.writes += 1
            if self.cut_after_writes is not None and self.writes > self.cut_after_writes:
                self.cut = True
                return []
            buffer_page, flash_page, count = struct.unpack_from("<HHH", data, 2)
            page_size = GEOMETRY[target][0]
            chunk = self.buffers[target][buffer_page * page_size : (buffer_page + count) * page_size]
            self.flash[target][flash_page * page_size : flash_page * page_size + len(chunk)] = chunk
            return [bytes([target, 0x18, 1, 0])]
        if command == 0x1C and target in GEOMETRY:
            page, offset = struct.unpack_from("<HH", data, 2)
            start = page * GEOMETRY[target][0] + offset
            return [data[:6] + bytes(self.flash[target][start : start + 25])]
        if (target, command) == (NRF51, 0xFF):
            return [bytes([NRF51, 0xFF, 0])]
        if (target, command) == (NRF51, 0xF0) and data[2:3] == b"\x01":
            self.mode = "firmware"
            self.boots += 1
        return []


_SIM_URI = re.compile(r"^simboot://(\d+)(\?.*)?$")
_BOOT_URI = re.compile(r"^radio://0/0/2M/B1([0-9A-F]{8})(\?.*)?$")


class SimBootloaderDriver(CRTPDriver):
    devices: dict[int, SimBootloaderDevice] = {}

    def __init__(self) -> None:
        super().__init__()
        self.needs_resending = False
        self.device: SimBootloaderDevice | None = None
        self._answers: queue.Queue = queue.Queue()

    def connect(self, uri, radio_link_statistics_callback, link_error_callback):
        match = _SIM_URI.match(uri)
        if match and int(match.group(1)) in self.devices:
            self.device = self.devices[int(match.group(1))]
            return
        match = _BOOT_URI.match(uri)
        if match:
            address = int(match.group(1), 16)
            for device in self.devices.values():
                if device.address == address and device.mode == "bootloader":
                    self.device = device
                    return
        raise WrongUriType("not a simulated bootloader")

    def send_packet(self, pk):
        if self.device is not None and pk.header & 0xF3 == 0xF3:  # port 15, channel 3
            for answer in self.device.handle(bytes(pk.data)):
                self._answers.put(CRTPPacket(0xFF, answer))

    def receive_packet(self, wait=0):
        try:
            return self._answers.get_nowait()
        except queue.Empty:
            return None

    def close(self):
        self.device = None

    def get_status(self):
        return "simulated bootloader"

    def get_name(self):
        return "simboot"

    def scan_interface(self, address=None):
        return [[f"simboot://{n}", ""] for n in self.devices]


def serve(devices: dict[int, SimBootloaderDevice]):
    """Put the driver first in cflib's list (so it sees the bootloader's radio URI before the radio)."""
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    bound = type("BoundSimBootloaderDriver", (SimBootloaderDriver,), {"devices": devices})
    cflib.crtp.CLASSES.insert(0, bound)
    return bound


def stop_serving() -> None:
    cflib.crtp.CLASSES[:] = [c for c in cflib.crtp.CLASSES if not issubclass(c, SimBootloaderDriver)]
