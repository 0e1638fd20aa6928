"""The log table of contents as the ground station needs it: full name -> stored C type.

Sources: a live ``Crazyflie`` after connection (``cf.log.toc.toc``, group -> name -> LogTocElement), or
a TOC cache file offline. cflib's cache (``rw_cache`` directory, one ``<CRC as 8 hex digits>.json`` per
TOC) is a JSON object ``{group: {name: {"__class__": "LogTocElement", "ident": int, "group": str,
"name": str, "ctype": "float" | "uint8_t" | ..., "pytype": "<f", "access": int}}}``.
"""

from __future__ import annotations

import difflib
import json
from dataclasses import dataclass
from pathlib import Path

from neurocf_common.errors import UserFacingError

TYPE_SIZES = {
    "uint8_t": 1,
    "int8_t": 1,
    "uint16_t": 2,
    "int16_t": 2,
    "uint32_t": 4,
    "int32_t": 4,
    "float": 4,
    "FP16": 2,
}


@dataclass(frozen=True)
class LogToc:
    """Every log variable, by full name ``group.name``, with its stored C type."""

    types: dict[str, str]
    source: str = "TOC"

    def __contains__(self, name: str) -> bool:
        return name in self.types

    def close_names(self, name: str, count: int = 3) -> list[str]:
        """The TOC names most like ``name``: by spelling, then the same variable name in other groups."""
        close = difflib.get_close_matches(name, self.types, n=count, cutoff=0.6)
        short = name.rpartition(".")[2]
        for full in sorted(self.types):
            if len(close) >= count:
                break
            if full.rpartition(".")[2] == short and full not in close:
                close.append(full)
        return close


def toc_from_cache(path: Path) -> LogToc:
    """A LogToc from a cflib TOC cache file."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserFacingError(f"cannot read TOC cache {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise UserFacingError(f"TOC cache {path} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise UserFacingError(f"TOC cache {path}: expected an object of groups, found {type(data).__name__}")
    types: dict[str, str] = {}
    for group, entries in data.items():
        if not isinstance(entries, dict):
            raise UserFacingError(f"TOC cache {path}: group {group!r} is not an object of variables")
        for name, element in entries.items():
            ctype = element.get("ctype") if isinstance(element, dict) else None
            if ctype not in TYPE_SIZES:
                raise UserFacingError(f"TOC cache {path}: {group}.{name} has unknown ctype {ctype!r}")
            types[f"{group}.{name}"] = ctype
    return LogToc(types, source=str(path))


def toc_from_crazyflie(cf) -> LogToc:
    """A LogToc from a connected cflib ``Crazyflie``."""
    toc = cf.log.toc.toc if cf.log.toc is not None else {}
    types = {
        f"{group}.{name}": element.ctype
        for group, entries in toc.items()
        for name, element in entries.items()
    }
    return LogToc(types, source=f"the log TOC of {getattr(cf, 'link_uri', 'the Crazyflie')}")
