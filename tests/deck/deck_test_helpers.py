"""Helpers of the deck tests (a uniquely named module: every test folder has its own conftest)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

DECK_DIR = Path(__file__).resolve().parents[2] / "deck_firmware"
HOST_BUILD = DECK_DIR / "build" / "host"


def run_replay(binary: Path, blob: Path, lines: list[str], tmp: Path, *args: str) -> list[list[str]]:
    """deck_replay on the given input lines; returns each output line split into fields."""
    inp = tmp / "replay_input.txt"
    inp.write_text("\n".join(lines) + "\n")
    out = subprocess.run(
        [str(binary), *args, str(blob), str(inp)], capture_output=True, text=True, check=True
    )
    return [line.split() for line in out.stdout.splitlines()]


def f32_lines(reset, setpoint: np.ndarray, measured: np.ndarray) -> list[str]:
    """deck_replay input lines from f32 arrays [T, 3] (%.9g round-trips f32 exactly)."""
    return [
        f"{int(r)} " + " ".join(f"{v:.9g}" for v in (*sp, *m))
        for r, sp, m in zip(reset, setpoint.astype(np.float32), measured.astype(np.float32), strict=True)
    ]
