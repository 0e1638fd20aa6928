"""The simulated firmware's log variables and parameters: the one table that the control stack fills and
the CRTP log and param ports serve as their TOCs.

Each entry has the firmware's group and name (``gyro.x``, ``pid_rate.roll_kp``, ...) and C type, and
reads (and, for writable parameters, writes) live simulator state through callables, so a parameter set
over cflib changes the simulation on its next step. Order of insertion is the TOC order, as in the
firmware where the linker lays out the LOG_GROUP/PARAM_GROUP sections.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

# C type name -> struct code, as the firmware's log.h/param.h type table knows them.
CTYPE_STRUCT = {
    "uint8_t": "B",
    "uint16_t": "H",
    "uint32_t": "I",
    "int8_t": "b",
    "int16_t": "h",
    "int32_t": "i",
    "float": "f",
}

Getter = Callable[[], float | int]
Setter = Callable[[float | int], None]


@dataclass(frozen=True)
class FwVariable:
    group: str
    name: str
    ctype: str
    get: Getter
    set: Setter | None = None  # None: read-only (always for log variables)
    persistent: bool = False  # parameters only: can be stored in the simulated EEPROM

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def size(self) -> int:
        return struct.calcsize("<" + CTYPE_STRUCT[self.ctype])

    def pack(self) -> bytes:
        """The current value in the firmware's little-endian wire form."""
        value = self.get()
        code = CTYPE_STRUCT[self.ctype]
        if code != "f":
            value = int(value)
        return struct.pack("<" + code, value)

    def unpack(self, data: bytes) -> float | int:
        return struct.unpack("<" + CTYPE_STRUCT[self.ctype], data[: self.size])[0]


class VariableTable:
    """Ordered log variables and parameters of one simulated Crazyflie (no global state: one per sim)."""

    def __init__(self) -> None:
        self._log: list[FwVariable] = []
        self._params: list[FwVariable] = []
        self._names: set[tuple[str, str]] = set()

    def _check_new(self, kind: str, group: str, name: str, ctype: str) -> None:
        if ctype not in CTYPE_STRUCT:
            raise ValueError(f"{kind} {group}.{name}: unknown C type {ctype!r}")
        if (kind, f"{group}.{name}") in self._names:
            raise ValueError(f"{kind} {group}.{name} is already defined")
        self._names.add((kind, f"{group}.{name}"))

    def add_log(self, group: str, name: str, ctype: str, get: Getter) -> FwVariable:
        self._check_new("log", group, name, ctype)
        var = FwVariable(group, name, ctype, get)
        self._log.append(var)
        return var

    def add_param(
        self,
        group: str,
        name: str,
        ctype: str,
        get: Getter,
        set: Setter | None = None,  # noqa: A002 - mirrors FwVariable.set
        persistent: bool = False,
    ) -> FwVariable:
        self._check_new("param", group, name, ctype)
        var = FwVariable(group, name, ctype, get, set, persistent)
        self._params.append(var)
        return var

    def log_variables(self) -> list[FwVariable]:
        return list(self._log)

    def params(self) -> list[FwVariable]:
        return list(self._params)

    def find_param(self, full_name: str) -> FwVariable:
        for var in self._params:
            if var.full_name == full_name:
                return var
        raise KeyError(full_name)

    def find_log(self, full_name: str) -> FwVariable:
        for var in self._log:
            if var.full_name == full_name:
                return var
        raise KeyError(full_name)
