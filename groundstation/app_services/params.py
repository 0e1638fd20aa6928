"""The parameter table of a connected Crazyflie: rows to browse and search, setting a value (confirmed by
the firmware) and storing it persistently (in the Crazyflie's EEPROM, for parameters the firmware marks
persistent). Setting reuses the flight tests' ``set_param``; nothing here keeps its own copy of values."""

from __future__ import annotations

import threading
from dataclasses import dataclass

from groundstation.crazyflie.params import set_param
from neurocf_common.errors import UserFacingError

STORE_TIMEOUT_S = 2.0


@dataclass(frozen=True)
class ParamRow:
    name: str
    ctype: str
    writable: bool
    persistent: bool
    value: str


def param_rows(link) -> list[ParamRow]:
    """Every parameter of the Crazyflie on ``link`` with its latest value as cflib holds it (read once at
    connection), sorted by name."""
    cf = link.cf
    toc = cf.param.toc.toc if cf.param.toc is not None else {}
    values = cf.param.values
    rows = []
    for group, entries in toc.items():
        for name, element in entries.items():
            rows.append(
                ParamRow(
                    f"{group}.{name}",
                    element.ctype,
                    element.get_readable_access() == "RW",
                    bool(element.is_persistent()),
                    str(values.get(group, {}).get(name, "")),
                )
            )
    return sorted(rows, key=lambda r: r.name)


def filter_rows(rows: list[ParamRow], query: str) -> list[ParamRow]:
    """Rows whose name contains every word of ``query`` (case-insensitive)."""
    words = query.lower().split()
    return [r for r in rows if all(w in r.name.lower() for w in words)]


def parse_value(row: ParamRow, text: str) -> float:
    """The typed value for ``row`` from what the operator typed; UserFacingError naming the parameter."""
    try:
        value = float(text.strip())
    except ValueError:
        raise UserFacingError(f"{row.name}: {text!r} is not a number") from None
    if row.ctype != "float" and value != int(value):
        raise UserFacingError(f"{row.name} is {row.ctype}: {text!r} is not a whole number")
    return value if row.ctype == "float" else int(value)


def set_value(link, row: ParamRow, text: str) -> float:
    """Set ``row`` to what the operator typed; returns the value once the Crazyflie has confirmed it."""
    if not row.writable:
        raise UserFacingError(f"parameter {row.name} is read-only")
    value = parse_value(row, text)
    set_param(link.cf, row.name, value)
    return value


def store_persistent(link, name: str, timeout_s: float = STORE_TIMEOUT_S) -> None:
    """Store the current value of ``name`` in the Crazyflie's EEPROM; UserFacingError if it cannot."""
    done = threading.Event()
    outcome: list[bool] = []

    def stored(_name: str, success: bool) -> None:
        outcome.append(bool(success))
        done.set()

    try:
        link.cf.param.persistent_store(name, stored)
    except AttributeError as exc:
        raise UserFacingError(f"parameter {name} is not persistent; it cannot be stored") from exc
    if not done.wait(timeout_s):
        raise UserFacingError(f"the Crazyflie did not confirm storing {name} within {timeout_s:g} s")
    if not outcome[0]:
        raise UserFacingError(f"the Crazyflie refused to store {name}")
