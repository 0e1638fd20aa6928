"""The URIs the operator connected to, most recent first, kept in
``$XDG_CONFIG_HOME/neuro-crazyflie/uri-history.json`` (a JSON list of strings, at most ``LIMIT``).

A missing or unreadable file is an empty history; a file that is not a list of strings is ignored with
a note rather than overwritten, so nothing the operator wrote is lost."""

from __future__ import annotations

import json
import os
from pathlib import Path

LIMIT = 20
SIMULATOR_URI = "sim://0"


def default_path() -> Path:
    root = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return root / "neuro-crazyflie" / "uri-history.json"


def load_history(path: Path) -> tuple[list[str], str]:
    """(URIs most recent first, a note when the file could not be used)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return [], ""
    except (OSError, json.JSONDecodeError) as exc:
        return [], f"{path}: URI history not readable ({exc}); starting empty"
    if not isinstance(data, list) or not all(isinstance(u, str) for u in data):
        return [], f"{path}: URI history is not a JSON list of strings; ignored"
    return data[:LIMIT], ""


def remember(history: list[str], uri: str) -> list[str]:
    """The history with ``uri`` moved (or added) to the front."""
    return [uri] + [u for u in history if u != uri][: LIMIT - 1]


def save_history(path: Path, history: list[str]) -> str:
    """Write the history; returns a note when it could not be written (never raises)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_suffix(".tmp")
        temporary.write_text(json.dumps(history[:LIMIT], indent=1) + "\n", encoding="utf-8")
        temporary.replace(path)
    except OSError as exc:
        return f"{path}: cannot save the URI history ({exc.strerror})"
    return ""


def default_uri(found: list[str], history: list[str]) -> str:
    """What the URI field starts with: the first radio/USB Crazyflie found, else the last one used, else
    the simulator."""
    hardware = [u for u in found if not u.startswith("sim://")]
    if hardware:
        return hardware[0]
    if history:
        return history[0]
    return SIMULATOR_URI
