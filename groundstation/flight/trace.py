"""One flight as columns over time, and the commands that shaped it.

A ``FlightTrace`` is what the metrics and plots read, whoever produced it: the runner (``runs.py`` writes
and reads it as a run CSV plus a JSON side file) or the authors' position-test logger
(``position_test_csv.py``). Columns are named as in docs/flight-tests.md: ``target_x`` ... ``x`` ...
``roll`` ... ``roll_rate`` ... and the controller's terms. ``commands`` are the high-level commands with
the time they were sent; a metric's windows start and end on them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Command:
    """A high-level command as sent: ``kind`` is takeoff, go_to, hold, land or stop."""

    time_s: float
    kind: str
    target: tuple[float, float, float] | None = None
    duration_s: float = 0.0
    measure: bool = False


@dataclass
class FlightTrace:
    time_s: np.ndarray
    columns: dict[str, np.ndarray]
    commands: list[Command] = field(default_factory=list)
    controller: str = "unknown"
    failed: bool = False
    failure: str = ""
    source: Path | None = None

    def __post_init__(self) -> None:
        for name, values in self.columns.items():
            if len(values) != len(self.time_s):
                raise ValueError(f"column {name} has {len(values)} samples, time has {len(self.time_s)}")

    def column(self, name: str) -> np.ndarray:
        if name not in self.columns:
            where = f" in {self.source}" if self.source else ""
            raise KeyError(f"no column {name!r}{where}; columns are {', '.join(sorted(self.columns))}")
        return self.columns[name]

    @property
    def label(self) -> str:
        return self.source.name if self.source else self.controller
