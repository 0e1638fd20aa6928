"""The param port (2), as param_task.c / param_logic.c in crazyflie-firmware 2026.08 serve it.

Channels: 0 TOC, 1 read, 2 write, 3 misc. Ids are le16 TOC ids (protocol v2).

- TOC: ``[3]`` -> ``[3, le16 count, le32 crc]``; ``[2, le16 id]`` -> ``[2, le16 id, type, group NUL name
  NUL]`` (``[2]`` past the end).
- Read ``[le16 id]`` -> ``[le16 id, 0, value]``, or ``[le16 id, ENOENT]``.
- Write ``[le16 id, value]`` -> the request echoed unchanged once the value is set (cflib takes the echo
  as the new value); ``[le16 id, 2]`` for an unknown id; no answer for a read-only parameter. If the
  simulator's setter raises, the answer carries the value it still holds (cflib must get an answer, or
  its parameter queue stalls) and the refusal is kept in ``failed_writes``.
- Misc, each answer starting with the request's first three bytes ``[cmd, le16 id]``:
  set-by-name (0) ``[0, group NUL name NUL type value]`` -> ``[0, group NUL name NUL errno]`` (ENOENT,
  EINVAL type mismatch, EACCES read-only); extended type (2) -> ``[.., type]`` / ``[.., 2]``; extended
  type v2 (7) -> ``[.., 0, type]`` / ``[.., ENOENT]``; persistent store (3) / clear (5) -> ``[.., 0]`` or
  ``[.., ENOENT]`` (not persistent, or nothing stored to clear); persistent state (4) -> ``[.., stored 0|1,
  default, stored value if stored]``; default value (6) -> ``[.., default]`` / ``[.., 2]``; default value
  v2 (8) -> ``[.., 0, default]`` / ``[.., ENOENT]`` (read-only parameters have no default).

The default of a parameter is its value when the service was created (the firmware's compiled-in
initial value); the persistent store is this service's own key-value memory, as the EEPROM is.
"""

from __future__ import annotations

import errno
import struct

from crazyflie_sim.crtp.packets import Packet, Port
from crazyflie_sim.crtp.toc_tables import (
    PARAM_EXTENDED,
    PARAM_EXTENDED_PERSISTENT,
    PARAM_RONLY,
    Toc,
    TocEntry,
    build_toc,
    item_payload,
    param_type_byte,
)
from crazyflie_sim.firmware.variables import VariableTable

TOC_CH, READ_CH, WRITE_CH, MISC_CH = 0, 1, 2, 3
CMD_GET_ITEM_V2, CMD_GET_INFO_V2 = 2, 3
PARAM_NOT_FOUND = 2
(
    MISC_SETBYNAME,
    MISC_VALUE_UPDATED,
    MISC_GET_EXTENDED_TYPE,
    MISC_PERSISTENT_STORE,
    MISC_PERSISTENT_GET_STATE,
    MISC_PERSISTENT_CLEAR,
    MISC_GET_DEFAULT_VALUE,
    MISC_GET_EXTENDED_TYPE_V2,
    MISC_GET_DEFAULT_VALUE_V2,
) = range(9)


class ParamService:
    """Parameters of one simulated Crazyflie, their defaults and their persistent store."""

    def __init__(self, variables: VariableTable) -> None:
        self._variables = variables
        self._toc: Toc | None = None
        self.defaults: dict[str, bytes] = {var.full_name: var.pack() for var in variables.params()}
        self.stored: dict[str, bytes] = {}
        self.failed_writes: list[str] = []  # "name: error" of writes the simulator's setter refused

    @property
    def toc(self) -> Toc:
        current = self._variables.params()
        if self._toc is None or len(self._toc) != len(current):
            for var in current:
                self.defaults.setdefault(var.full_name, var.pack())
            self._toc = build_toc(current, param_type_byte)
        return self._toc

    def handle(self, packet: Packet) -> list[Packet]:
        data = packet.data
        if packet.channel == TOC_CH and data:
            return self._handle_toc(data)
        if len(data) < 2:
            return []
        if packet.channel == READ_CH:
            return [self._read(data)]
        if packet.channel == WRITE_CH:
            return self._write(data)
        if packet.channel == MISC_CH:
            reply = self._misc(data)
            return [Packet(Port.PARAM, MISC_CH, reply)] if reply is not None else []
        return []

    def _handle_toc(self, data: bytes) -> list[Packet]:
        toc = self.toc
        if data[0] == CMD_GET_INFO_V2:
            return [Packet(Port.PARAM, TOC_CH, struct.pack("<BHI", CMD_GET_INFO_V2, len(toc), toc.crc))]
        if data[0] == CMD_GET_ITEM_V2 and len(data) >= 3:
            entry = toc.get(struct.unpack_from("<H", data, 1)[0])
            if entry is None:
                return [Packet(Port.PARAM, TOC_CH, bytes((CMD_GET_ITEM_V2,)))]
            return [Packet(Port.PARAM, TOC_CH, item_payload(CMD_GET_ITEM_V2, entry))]
        return []

    def _entry(self, data: bytes, offset: int) -> TocEntry | None:
        return self.toc.get(struct.unpack_from("<H", data, offset)[0])

    def _read(self, data: bytes) -> Packet:
        entry = self._entry(data, 0)
        if entry is None:
            return Packet(Port.PARAM, READ_CH, data[:2] + bytes((errno.ENOENT,)))
        return Packet(Port.PARAM, READ_CH, data[:2] + b"\0" + entry.variable.pack())

    def _write(self, data: bytes) -> list[Packet]:
        entry = self._entry(data, 0)
        if entry is None:
            return [Packet(Port.PARAM, WRITE_CH, data[:2] + bytes((PARAM_NOT_FOUND,)))]
        var = entry.variable
        if var.set is None or len(data) < 2 + var.size:
            return []
        try:
            var.set(var.unpack(data[2:]))
        except Exception as exc:  # noqa: BLE001 - the simulator refused: answer with what it holds
            self.failed_writes.append(f"{var.full_name}: {exc}")
            return [Packet(Port.PARAM, WRITE_CH, data[:2] + var.pack())]
        return [Packet(Port.PARAM, WRITE_CH, data)]

    def _misc(self, data: bytes) -> bytes | None:
        command = data[0]
        if command == MISC_SETBYNAME:
            return self._set_by_name(data)
        if len(data) < 3:
            return None
        head = data[:3]
        entry = self._entry(data, 1)
        var = entry.variable if entry is not None else None
        if command in (MISC_GET_EXTENDED_TYPE, MISC_GET_EXTENDED_TYPE_V2):
            extended = entry is not None and entry.type_byte & PARAM_EXTENDED
            if command == MISC_GET_EXTENDED_TYPE:
                return head + bytes((PARAM_EXTENDED_PERSISTENT if extended else PARAM_NOT_FOUND,))
            return head + (bytes((0, PARAM_EXTENDED_PERSISTENT)) if extended else bytes((errno.ENOENT,)))
        if command == MISC_PERSISTENT_STORE:
            if var is None or not var.persistent:
                return head + bytes((errno.ENOENT,))
            self.stored[var.full_name] = var.pack()
            return head + b"\0"
        if command == MISC_PERSISTENT_CLEAR:
            removed = var is not None and self.stored.pop(var.full_name, None) is not None
            return head + (b"\0" if removed else bytes((errno.ENOENT,)))
        if command == MISC_PERSISTENT_GET_STATE:
            if var is None:
                return head + bytes((PARAM_NOT_FOUND,))
            stored = self.stored.get(var.full_name)
            default = self.defaults[var.full_name]
            return head + (b"\1" + default + stored if stored is not None else b"\0" + default)
        if command in (MISC_GET_DEFAULT_VALUE, MISC_GET_DEFAULT_VALUE_V2):
            has_default = entry is not None and not entry.type_byte & PARAM_RONLY
            if command == MISC_GET_DEFAULT_VALUE:
                return head + (self.defaults[var.full_name] if has_default else bytes((PARAM_NOT_FOUND,)))
            return head + (b"\0" + self.defaults[var.full_name] if has_default else bytes((errno.ENOENT,)))
        return None

    def _set_by_name(self, data: bytes) -> bytes | None:
        padded = data.ljust(30, b"\0")  # the firmware parses its zeroed 30-byte buffer
        parts = padded[1:].split(b"\0", 2)
        if len(parts) < 3:
            return None
        group, name, rest = parts
        type_offset = 1 + len(group) + 1 + len(name) + 1
        if type_offset >= 30:
            return None
        wanted_type = rest[0]
        ret = 0
        try:
            var = self._variables.find_param(
                f"{group.decode('ascii', 'replace')}.{name.decode('ascii', 'replace')}"
            )
        except KeyError:
            ret = errno.ENOENT
        else:
            entry = next(e for e in self.toc.entries if e.variable is var)
            if wanted_type != entry.type_byte & ~(PARAM_RONLY | PARAM_EXTENDED | 0x20):
                ret = errno.EINVAL
            elif var.set is None:
                ret = errno.EACCES
            else:
                var.set(var.unpack(padded[type_offset + 1 :]))
        return data[:type_offset] + bytes((ret,))
