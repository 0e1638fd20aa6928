"""Link (15), platform (13), supervisor (9), memory (4) and console (0) ports, as crazyflie-firmware
2026.08 serves them (crtpservice.c, platformservice.c, crtp_supervisor.c, crtp_mem.c, console.c).

- Link 15: channel 0 echo (cflib's latency ping comes back unchanged); channel 1 source ->
  30 bytes ``"Bitcraze Crazyflie"`` NUL-padded (cflib's protocol-versioning probe); channel 2 sink: dropped.
- Platform 13, channel 1 version: ``[0]`` -> ``[0, le32 12]`` (CRTP protocol 12); ``[1]`` -> ``[1,
  firmware tag]``; ``[2]`` -> ``[2, device type name]``. Channel 0 commands are echoed after processing:
  arm ``[1, arm]`` -> ``[1, success, is armed]`` (``[1, 0, is armed]`` without argument); crash recovery
  ``[2]`` -> ``[2, success, not crashed]``; user notification ``[3, ok]`` -> an empty packet; continuous
  wave ``[0, on]`` -> echoed unchanged. Channel 2 is the app channel (payloads up to 30 bytes both ways;
  longer ones from the application are cut to 30 as appchannelSendPacket does).
- Supervisor 9: channel 0 ``[cmd]`` -> ``[0x80 | cmd, value]``, one bit for queries 1-11 and the
  le16 state bit field for 0x0C; channel 1: emergency stop (3), emergency-stop watchdog (4), arm
  ``[1, arm]`` -> ``[0x81, success, is armed]``, recovery ``[2]`` -> ``[0x82, success, not crashed]``.
- Memory 4: no memories. Channel 0 ``[1]`` -> ``[1, 0]``, ``[2, id]`` -> ``[2, id]``; reads and writes
  answer ``[id, le32 address, EIO]``.
- Console 0: the simulator's new text, cut into packets of at most 30 bytes without splitting a UTF-8
  character.
"""

from __future__ import annotations

import errno
import struct

from crazyflie_sim.crtp.packets import MAX_DATA_SIZE, Packet, Port
from crazyflie_sim.crtp.target import SimTarget

PROTOCOL_VERSION = 12
FIRMWARE_TAG = "2026.08"
DEVICE_TYPE_NAME = "Crazyflie 2.1"
SOURCE_STRING = b"Bitcraze Crazyflie"
SUPERVISOR_RESPONSE = 0x80
SUPERVISOR_BITFIELD = 0x0C


def supervisor_bitfield(sim: SimTarget) -> int:
    getter = getattr(sim, "supervisor_bitfield", None)
    if getter is not None:
        return int(getter()) & 0xFFFF
    try:
        return int(sim.variables.find_log("supervisor.info").get()) & 0xFFFF
    except KeyError:
        return 0


def _request_arming(sim: SimTarget, arm: bool) -> tuple[bool, bool]:
    result = sim.request_arming(arm)
    success = True if result is None else bool(result)
    return success, bool(supervisor_bitfield(sim) >> 1 & 1)


def _request_recovery(sim: SimTarget) -> tuple[bool, bool]:
    recover = getattr(sim, "request_crash_recovery", None)
    success = bool(recover()) if recover is not None else False
    return success, not bool(supervisor_bitfield(sim) >> 7 & 1)


def handle_link(packet: Packet) -> list[Packet]:
    if packet.channel == 0:
        return [packet]
    if packet.channel == 1:
        return [Packet(Port.LINK, 1, SOURCE_STRING.ljust(MAX_DATA_SIZE, b"\0"))]
    return []


def handle_platform(sim: SimTarget, packet: Packet) -> list[Packet]:
    data = packet.data
    if packet.channel == 2:
        sim.appchannel_receive(bytes(data))
        return []
    if not data:
        return []
    if packet.channel == 1:
        if data[0] == 0:
            return [Packet(Port.PLATFORM, 1, struct.pack("<Bi", 0, PROTOCOL_VERSION))]
        if data[0] in (1, 2):
            text = (FIRMWARE_TAG if data[0] == 1 else DEVICE_TYPE_NAME).encode("ascii")[: MAX_DATA_SIZE - 1]
            return [Packet(Port.PLATFORM, 1, bytes((data[0],)) + text)]
        return []
    if packet.channel == 0:
        command = data[0]
        if command == 1:
            if len(data) < 2:
                return [Packet(Port.PLATFORM, 0, bytes((1, 0, supervisor_bitfield(sim) >> 1 & 1)))]
            success, armed = _request_arming(sim, bool(data[1]))
            return [Packet(Port.PLATFORM, 0, bytes((1, success, armed)))]
        if command == 2:
            success, not_crashed = _request_recovery(sim)
            return [Packet(Port.PLATFORM, 0, bytes((2, success, not_crashed)))]
        if command == 3:
            return [Packet(Port.PLATFORM, 0, b"")]
        return [packet]
    return []


def handle_supervisor(sim: SimTarget, packet: Packet) -> list[Packet]:
    data = packet.data
    if not data:
        return []
    command = data[0]
    if packet.channel == 0:
        bitfield = supervisor_bitfield(sim)
        if command == SUPERVISOR_BITFIELD:
            value = struct.pack("<H", bitfield)
        elif 1 <= command <= 11:
            value = bytes(((bitfield >> (command - 1)) & 1,))
        else:
            return []
        return [Packet(Port.SUPERVISOR, 0, bytes((SUPERVISOR_RESPONSE | command,)) + value)]
    if packet.channel == 1:
        if command == 3:
            sim.emergency_stop()
        elif command == 4:
            watchdog = getattr(sim, "emergency_stop_watchdog", None)
            if watchdog is not None:
                watchdog()
        elif command == 1 and len(data) >= 2:
            success, armed = _request_arming(sim, bool(data[1]))
            return [Packet(Port.SUPERVISOR, 1, bytes((SUPERVISOR_RESPONSE | 1, success, armed)))]
        elif command == 2:
            success, not_crashed = _request_recovery(sim)
            return [Packet(Port.SUPERVISOR, 1, bytes((SUPERVISOR_RESPONSE | 2, success, not_crashed)))]
    return []


def handle_mem(packet: Packet) -> list[Packet]:
    data = packet.data
    if not data:
        return []
    if packet.channel == 0:
        if data[0] == 1:
            return [Packet(Port.MEM, 0, bytes((1, 0)))]
        if data[0] == 2 and len(data) >= 2:
            return [Packet(Port.MEM, 0, bytes((2, data[1])))]
        return []
    if packet.channel in (1, 2) and len(data) >= 5:
        return [Packet(Port.MEM, packet.channel, bytes(data[:5]) + bytes((errno.EIO,)))]
    return []


def console_packets(text: str) -> list[Packet]:
    """Console text in packets of at most 30 bytes, each a whole number of UTF-8 characters."""
    packets: list[Packet] = []
    chunk = b""
    for char in text:
        encoded = char.encode("utf-8")
        if len(chunk) + len(encoded) > MAX_DATA_SIZE:
            packets.append(Packet(Port.CONSOLE, 0, chunk))
            chunk = b""
        chunk += encoded
    if chunk:
        packets.append(Packet(Port.CONSOLE, 0, chunk))
    return packets


def console_text(lines: list[str] | str | None) -> str:
    if not lines:
        return ""
    if isinstance(lines, str):
        return lines
    return "".join(line if line.endswith("\n") else line + "\n" for line in lines)


def appchannel_packet(data: bytes) -> Packet:
    return Packet(Port.PLATFORM, 2, bytes(data[:MAX_DATA_SIZE]))
