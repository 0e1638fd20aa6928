"""Setpoint ports: RPYT (3), generic commander (7), high-level commander (8) and localization (6), decoded
as crtp_commander*.c, crtp_commander_high_level.c and crtp_localization_service.c in crazyflie-firmware
2026.08 decode them. All little-endian, packed.

- Port 3 channel 0: ``<fffH`` roll, pitch (deg, as cflib sends them: already negated), yaw rate (deg/s),
  thrust (0-65535).
- Port 7 channel 0, ``[type, payload]``: stop 0; velocity world 1 (legacy) / 8 ``<ffff`` vx vy vz
  (m/s) yaw rate; z-distance 2 / 9 ``<ffff`` roll pitch (deg) yaw rate z (m); hover 5 / 10 ``<ffff`` vx vy
  (body, m/s) yaw rate z; position 7 ``<ffff`` x y z (m) yaw (deg); manual 11 ``<fffHB`` roll pitch yaw
  rate thrust rate-mode. Channel 1 (meta): ``[0, le32 ms]`` notify-setpoint-stop.
- Port 8 channel 0, ``[cmd, group mask, ...]``, answered ``[request bytes 0-2, errno]`` (4 bytes):
  set group mask 0; take-off 1 ``<Bff`` (mask, height, duration); land 2 likewise; stop 3; go-to 4
  ``<BBfffff`` (mask, relative, x, y, z, yaw rad, duration); take-off v2 7 / land v2 8 ``<Bff?f`` (mask,
  height, yaw rad, use current yaw, duration); go-to v2 12 ``<BBBfffff`` (mask, relative, linear, ...).
  A command applies when its mask is 0 (all groups) or shares a bit with this Crazyflie's group mask
  (0 at boot). Trajectories, spirals and velocity take-offs answer ENOEXEC (not simulated).
- Port 6: channel 0 ``<fff`` external position; channel 1 ``[type, ...]``: emergency stop 3, its
  watchdog 4, external pose 8 ``<fffffff`` (x y z qx qy qz qw); channel 2 packed external positions,
  items ``<Bhhh`` (id, x y z in mm), taken when the id is this Crazyflie's (the radio address's low
  byte, 0xE7 by default).
"""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass

from crazyflie_sim.crtp.packets import Packet, Port
from crazyflie_sim.crtp.target import SimTarget

GENERIC_DECODERS = {
    1: ("setpoint_velocity_world", "<ffff"),
    2: ("setpoint_zdistance", "<ffff"),
    5: ("setpoint_hover", "<ffff"),
    7: ("setpoint_position", "<ffff"),
    8: ("setpoint_velocity_world", "<ffff"),
    9: ("setpoint_zdistance", "<ffff"),
    10: ("setpoint_hover", "<ffff"),
    11: ("setpoint_manual", "<fffHB"),
}
HL_SET_GROUP_MASK, HL_TAKEOFF, HL_LAND, HL_STOP, HL_GO_TO = 0, 1, 2, 3, 4
HL_TAKEOFF_2, HL_LAND_2, HL_GO_TO_2 = 7, 8, 12


@dataclass
class CommanderState:
    group_mask: int = 0
    my_id: int = 0xE7
    ignored: int = 0  # malformed or unsupported packets, for diagnostics


def _call(sim: SimTarget, method: str, *args) -> int:
    function = getattr(sim, method, None)
    if function is None:
        return errno.ENOEXEC
    result = function(*args)
    return result if isinstance(result, int) and not isinstance(result, bool) else 0


def handle_rpyt(sim: SimTarget, state: CommanderState, packet: Packet) -> list[Packet]:
    if packet.channel == 0 and len(packet.data) >= 14:
        roll, pitch, yawrate, thrust = struct.unpack_from("<fffH", packet.data)
        sim.setpoint_rpyt(roll, pitch, yawrate, thrust)
    else:
        state.ignored += 1
    return []


def handle_generic(sim: SimTarget, state: CommanderState, packet: Packet) -> list[Packet]:
    data = packet.data
    if not data:
        state.ignored += 1
        return []
    if packet.channel == 1:
        if data[0] == 0 and len(data) == 5:
            sim.notify_setpoint_stop(struct.unpack_from("<I", data, 1)[0])
        else:
            state.ignored += 1
        return []
    if packet.channel != 0:
        return []
    if data[0] == 0:
        sim.setpoint_stop()
        return []
    decoder = GENERIC_DECODERS.get(data[0])
    if decoder is None or len(data) - 1 != struct.calcsize(decoder[1]):
        state.ignored += 1
        return []
    method, layout = decoder
    if _call(sim, method, *struct.unpack_from(layout, data, 1)) == errno.ENOEXEC:
        state.ignored += 1
    return []


def _in_group(state: CommanderState, mask: int) -> bool:
    return mask == 0 or (mask & state.group_mask) != 0


def _high_level(sim: SimTarget, state: CommanderState, data: bytes) -> int:
    command, body = data[0], data[1:]

    def fields(layout: str):
        if len(body) < struct.calcsize(layout):
            raise ValueError
        return struct.unpack_from(layout, body)

    try:
        if command == HL_SET_GROUP_MASK:
            state.group_mask = fields("<B")[0]
            return 0
        if command in (HL_TAKEOFF, HL_LAND):
            mask, height, duration = fields("<Bff")
            method, yaw = ("hl_takeoff" if command == HL_TAKEOFF else "hl_land"), None
        elif command in (HL_TAKEOFF_2, HL_LAND_2):
            mask, height, yaw, use_current_yaw, duration = fields("<Bff?f")
            method = "hl_takeoff" if command == HL_TAKEOFF_2 else "hl_land"
            yaw = None if use_current_yaw else yaw
        elif command == HL_STOP:
            return _call(sim, "hl_stop") if _in_group(state, fields("<B")[0]) else 0
        elif command in (HL_GO_TO, HL_GO_TO_2):
            if command == HL_GO_TO:
                mask, relative, x, y, z, yaw, duration = fields("<BBfffff")
            else:
                mask, relative, _linear, x, y, z, yaw, duration = fields("<BBBfffff")
            if not _in_group(state, mask):
                return 0
            return _call(sim, "hl_go_to", x, y, z, yaw, duration, bool(relative))
        else:
            return errno.ENOEXEC
    except ValueError:
        return errno.EINVAL
    if not _in_group(state, mask):
        return 0
    return _call(sim, method, height, duration, yaw)


def handle_high_level(sim: SimTarget, state: CommanderState, packet: Packet) -> list[Packet]:
    if packet.channel != 0 or not packet.data:
        return []
    ret = _high_level(sim, state, packet.data) & 0xFF
    head = packet.data[:3].ljust(3, b"\0")
    return [Packet(Port.SETPOINT_HL, 0, head + bytes((ret,)))]


def handle_localization(sim: SimTarget, state: CommanderState, packet: Packet) -> list[Packet]:
    data = packet.data
    if packet.channel == 0 and len(data) >= 12:
        sim.extpos(*struct.unpack_from("<fff", data))
    elif packet.channel == 1 and data:
        if data[0] == 3:
            sim.emergency_stop()
        elif data[0] == 4:
            _call(sim, "emergency_stop_watchdog")
        elif data[0] == 8 and len(data) >= 29:
            sim.extpose(*struct.unpack_from("<fffffff", data, 1))
        else:
            state.ignored += 1
    elif packet.channel == 2:
        for offset in range(0, len(data) - 6, 7):
            ident, x_mm, y_mm, z_mm = struct.unpack_from("<Bhhh", data, offset)
            if ident == state.my_id:
                sim.extpos(x_mm / 1000.0, y_mm / 1000.0, z_mm / 1000.0)
    else:
        state.ignored += 1
    return []
