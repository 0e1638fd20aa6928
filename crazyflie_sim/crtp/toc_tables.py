"""Tables of contents for the log and param ports, laid out as the firmware's linker sections are.

The firmware keeps each group as a run of entries: a group-start entry (type ``0x81``, the group's name),
the variables, and a group-stop entry (type ``0x80``, named ``stop_<group>``). Variables are numbered
0, 1, 2, ... skipping the group entries; that number is the TOC id cflib uses.

TOC CRC (log.c ``logInit``, param_logic.c ``paramLogicInit``): over every entry in order, group entries
included, ``crc_k = CRC32(le32(crc_{k-1}) || type_k || name_k)`` with ``crc_0 = 0`` and CRC32 the
standard reflected 0xEDB88320 polynomial (``zlib.crc32``). Any change of a name, type or order changes it,
which is what cflib's TOC cache keys on.

Type bytes. Log: uint8 1, uint16 2, uint32 3, int8 4, int16 5, int32 6, float 7. Param: int8 0x00,
int16 0x01, int32 0x02, float 0x06, uint8 0x08, uint16 0x09, uint32 0x0A, ORed with ``0x40`` for
read-only and ``0x10`` (extended type follows: persistent) for persistent parameters.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

from crazyflie_sim.firmware.variables import FwVariable

GROUP_START = 0x81
GROUP_STOP = 0x80
PARAM_RONLY = 0x40
PARAM_EXTENDED = 0x10
PARAM_EXTENDED_PERSISTENT = 0x01  # the extended-type byte of a persistent parameter

LOG_TYPE = {"uint8_t": 1, "uint16_t": 2, "uint32_t": 3, "int8_t": 4, "int16_t": 5, "int32_t": 6, "float": 7}
PARAM_TYPE = {
    "int8_t": 0x00,
    "int16_t": 0x01,
    "int32_t": 0x02,
    "float": 0x06,
    "uint8_t": 0x08,
    "uint16_t": 0x09,
    "uint32_t": 0x0A,
}
# Size in bytes of a log type code (log.c typeLength), FP16 (8) included since cflib may fetch as it.
LOG_TYPE_SIZE = {1: 1, 2: 2, 3: 4, 4: 1, 5: 2, 6: 4, 7: 4, 8: 2}

MAX_NAME_BYTES = 26  # group + name + two NULs must fit a CMD_GET_ITEM_V2 reply


@dataclass(frozen=True)
class TocEntry:
    ident: int
    type_byte: int
    variable: FwVariable


@dataclass(frozen=True)
class Toc:
    entries: tuple[TocEntry, ...]
    crc: int

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, ident: int) -> TocEntry | None:
        return self.entries[ident] if 0 <= ident < len(self.entries) else None


def log_type_byte(var: FwVariable) -> int:
    return LOG_TYPE[var.ctype]


def param_type_byte(var: FwVariable) -> int:
    type_byte = PARAM_TYPE[var.ctype]
    if var.set is None:
        type_byte |= PARAM_RONLY
    if var.persistent:
        type_byte |= PARAM_EXTENDED
    return type_byte


def build_toc(variables: list[FwVariable], type_of) -> Toc:
    """Number the variables and chain the CRC over the firmware's section layout."""
    crc = 0
    entries: list[TocEntry] = []

    def chain(type_byte: int, name: str) -> None:
        nonlocal crc
        crc = zlib.crc32(struct.pack("<IB", crc, type_byte) + name.encode("ascii"))

    current_group: str | None = None
    for var in variables:
        if len(var.group) + len(var.name) + 2 > MAX_NAME_BYTES:
            raise ValueError(f"TOC name {var.full_name!r} is longer than the firmware allows (24 characters)")
        if var.group != current_group:
            if current_group is not None:
                chain(GROUP_STOP, f"stop_{current_group}")
            current_group = var.group
            chain(GROUP_START, var.group)
        type_byte = type_of(var)
        chain(type_byte, var.name)
        entries.append(TocEntry(len(entries), type_byte, var))
    if current_group is not None:
        chain(GROUP_STOP, f"stop_{current_group}")
    return Toc(tuple(entries), crc)


def item_payload(command: int, entry: TocEntry) -> bytes:
    """A CMD_GET_ITEM_V2 reply: command, le16 id, type, group NUL name NUL."""
    var = entry.variable
    names = var.group.encode("ascii") + b"\0" + var.name.encode("ascii") + b"\0"
    return struct.pack("<BHB", command, entry.ident, entry.type_byte) + names
