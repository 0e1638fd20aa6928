"""The µSD-card deck's event logging (``usddeck.c``), on a real directory that plays the card.

``config.txt`` in the firmware's format (``#`` starts a comment; one item per line)::

    1              version (must be 1)
    4096           buffer size in bytes (accepted, not needed here)
    log            file name stem: files are written as log00, log01, ... (first free number)
    0              enable on startup (1: logging starts at boot)
    on:fixedFrequency
    500            frequency in Hz (the stabilizer runs at 1 kHz: every 1000 / f ticks)
    1              mode: 0 disabled, 1 synchronous with the stabilizer, 2 asynchronous
    gyro.x         log variables, one per line, until the next "on:" or the end
    ...

Only the ``fixedFrequency`` event exists in the simulator; other ``on:`` events are skipped with a console
message, as the firmware does with unknown events and unknown variables. ``usd.logging`` starts a new file
(1) and stops it (0): the file is then closed with its CRC32 trailer (usdlog v2, written through
``training.data.usdlog.UsdLogWriter``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crazyflie_sim.firmware.variables import CTYPE_STRUCT, FwVariable, VariableTable
from neurocf_common.errors import UserFacingError
from training.data.usdlog import FIXED_FREQUENCY_ID, UsdLogWriter, fixed_frequency_event

FLUSH_ROWS = 250
MAX_FILES = 100
MAX_VARIABLES = 100


def card_dir(usd_root: Path, index: int) -> Path:
    """The card of simulated Crazyflie ``index`` when a fleet's cards live under ``usd_root``: the
    directory ``usd_root/index`` (created; it needs a ``config.txt`` for logging to work)."""
    card = Path(usd_root) / str(index)
    try:
        card.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserFacingError(f"cannot create the simulated µSD card {card}: {exc}") from exc
    return card


@dataclass(frozen=True)
class UsdConfig:
    buffer_size: int
    filename: str
    enable_on_startup: bool
    frequency_hz: int
    mode: int
    variables: tuple[str, ...]
    skipped: tuple[str, ...]  # lines the firmware would skip (unknown events)


def _lines(text: str) -> list[str]:
    out = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            out.append(line)
    return out


def parse_config(text: str, source: str = "config.txt") -> UsdConfig:
    lines = _lines(text)

    def number(index: int, what: str) -> int:
        if index >= len(lines):
            raise UserFacingError(f"{source}: ends before the {what} (line {index + 1} of the settings)")
        try:
            return int(lines[index])
        except ValueError:
            raise UserFacingError(f"{source}: {what} must be an integer, got {lines[index]!r}") from None

    version = number(0, "version")
    if version != 1:
        raise UserFacingError(f"{source}: version must be 1, got {version}")
    buffer_size = number(1, "buffer size")
    if len(lines) < 3:
        raise UserFacingError(f"{source}: ends before the file name")
    filename = lines[2]
    enable = number(3, "enable-on-startup flag")
    frequency, mode = 10, 0
    variables: list[str] = []
    skipped: list[str] = []
    index = 4
    in_fixed = False
    while index < len(lines):
        line = lines[index]
        if line.startswith("on:"):
            in_fixed = line[3:] == "fixedFrequency"
            if in_fixed:
                frequency = number(index + 1, "frequency")
                mode = number(index + 2, "mode")
                index += 3
                continue
            skipped.append(line)
        elif in_fixed:
            variables.append(line)
        index += 1
    if frequency <= 0 or frequency > 1000:
        raise UserFacingError(f"{source}: frequency must be 1..1000 Hz, got {frequency}")
    if mode not in (0, 1, 2):
        raise UserFacingError(f"{source}: mode must be 0, 1 or 2, got {mode}")
    return UsdConfig(buffer_size, filename, bool(enable), frequency, mode, tuple(variables), tuple(skipped))


class UsdCard:
    def __init__(self, directory: Path, table: VariableTable, console: Callable[[str], None]) -> None:
        self.directory = Path(directory)
        self.table = table
        self.console = console
        self.config: UsdConfig | None = None
        self.config_ok = False
        self.enabled = False
        self.variables: list[FwVariable] = []
        self.files: list[Path] = []
        self._writer: UsdLogWriter | None = None
        self._rows: list[list[float]] = []
        self._stamps: list[int] = []
        self._ticks = 2
        self._load()

    def _load(self) -> None:
        path = self.directory / "config.txt"
        if not path.is_file():
            self.console(f"USD: no {path}: Config read [FAIL].")
            return
        try:
            self.config = parse_config(path.read_text(errors="replace"), str(path))
        except UserFacingError as err:
            self.console(f"USD: {err}. Config read [FAIL].")
            return
        for line in self.config.skipped:
            self.console(f"USD: Unknown event {line[3:]}")
        for name in self.config.variables:
            try:
                var = self.table.find_log(name)
            except KeyError:
                self.console(f"USD: Unknown log variable {name}")
                continue
            if len(self.variables) < MAX_VARIABLES:
                self.variables.append(var)
        self._ticks = max(1, 1000 // self.config.frequency_hz)
        self.config_ok = True
        self.console("USD: Config read [OK].")
        if self.config.enable_on_startup:
            self.start()

    def _next_path(self) -> Path:
        stem = self.config.filename if self.config else "log"
        for number in range(MAX_FILES):
            candidate = self.directory / f"{stem}{number:02d}"
            if not candidate.exists():
                return candidate
        raise UserFacingError(f"{self.directory}: all {MAX_FILES} log file names {stem}00..99 are taken")

    def start(self) -> bool:
        if self.enabled:
            return True
        if not self.config_ok or self.config is None or self.config.mode == 0:
            self.console("USD: logging not started (no valid config.txt or mode 0)")
            return False
        event = fixed_frequency_event((v.full_name, CTYPE_STRUCT[v.ctype]) for v in self.variables)
        try:
            path = self._next_path()
            self._writer = UsdLogWriter(path, [event], version=2)
        except (OSError, UserFacingError) as err:
            self.console(f"USD: cannot open a log file in {self.directory}: {err}")
            return False
        self.files.append(path)
        self.enabled = True
        self.console(f"USD: logging to {path.name}")
        return True

    def stop(self) -> None:
        if not self.enabled:
            return
        self._flush()
        assert self._writer is not None
        self._writer.close()
        self._writer = None
        self.enabled = False

    def should_log(self, tick: int) -> bool:
        return self.enabled and tick % self._ticks == 0

    def record(self, timestamp_us: int) -> None:
        self._stamps.append(timestamp_us)
        self._rows.append([v.get() for v in self.variables])
        if len(self._rows) >= FLUSH_ROWS:
            self._flush()

    def _flush(self) -> None:
        if not self._rows or self._writer is None:
            return
        values = np.asarray(self._rows, dtype=np.float64).reshape(len(self._rows), len(self.variables))
        columns = {"timestamp_us": np.asarray(self._stamps, dtype=np.int64)}
        for k, var in enumerate(self.variables):
            columns[var.full_name] = values[:, k]
        self._writer.write_columns(FIXED_FREQUENCY_ID, columns)
        self._writer.flush()
        self._rows.clear()
        self._stamps.clear()
