"""Run files: one CSV of samples and one JSON side file per run (format in docs/flight-tests.md).

``run_003.csv``: a header line of column names, ``time_s`` first, then one row per sample, plain
comma-separated floats (``nan`` where a value was not yet received). ``run_003.json``: the run's
controller, sequence, commands (time, kind, target, duration, measure), whether it failed and why.
``load_traces`` also accepts the authors' position-test CSVs and directories of either.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
import threading
from dataclasses import asdict
from pathlib import Path

import numpy as np

from groundstation.flight.position_test_csv import looks_like_position_test, read_position_test
from groundstation.flight.trace import Command, FlightTrace
from neurocf_common.errors import UserFacingError
from neurocf_common.files import GIB, check_input_file, read_input_text

RUN_FORMAT = "neuro-cf-run/1"
MAX_RUN_BYTES = 1 * GIB  # a run CSV at 100 Hz is a few MiB a minute


def run_paths(directory: Path, index: int) -> tuple[Path, Path]:
    stem = directory / f"run_{index:03d}"
    return stem.with_suffix(".csv"), stem.with_suffix(".json")


def write_run(directory: Path, index: int, trace: FlightTrace, sequence: str = "") -> Path:
    """Write the run's CSV and JSON side file, each through a temporary file and a rename (a full disk
    leaves no half file that reads as a run); returns the CSV's path."""
    directory.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = run_paths(directory, index)
    names = list(trace.columns)
    stream = io.StringIO(newline="")
    writer = csv.writer(stream)
    writer.writerow(["time_s", *names])
    for i, t in enumerate(trace.time_s):
        writer.writerow([_number(t), *(_number(trace.columns[n][i]) for n in names)])
    side = {
        "format": RUN_FORMAT,
        "controller": trace.controller,
        "sequence": sequence,
        "failed": trace.failed,
        "failure": trace.failure,
        "commands": [_finite(asdict(c)) for c in trace.commands],
    }
    write_text_atomic(json_path, json.dumps(side, indent=2) + "\n")
    write_text_atomic(csv_path, stream.getvalue())  # last: a CSV is a run only with its side file
    return csv_path


def keep_run(directory: Path, index: int, trace: FlightTrace, sequence: str = "") -> tuple[Path, str]:
    """``write_run``, and when ``directory`` cannot take it (full, read-only, gone) the same run in a
    rescue directory under the temporary directory. Returns the CSV's path and a note ("" when the run
    went where it was asked to)."""
    try:
        return write_run(directory, index, trace, sequence), ""
    except OSError as exc:
        rescue = Path(tempfile.gettempdir()) / f"neuro-crazyflie-rescue-{os.getpid()}"
        path = write_run(rescue, index, trace, sequence)
        return path, f"could not write to {directory} ({exc.strerror or exc}); kept in {rescue}"


def write_text_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` through a temporary file beside it and a rename; nothing is left on failure."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with tmp.open("w", encoding="utf-8", newline="") as stream:
            stream.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _finite(command: dict) -> dict:
    """A command for JSON, which has no NaN: unknown target coordinates become null."""
    if command["target"] is not None:
        command["target"] = [v if math.isfinite(v) else None for v in command["target"]]
    return command


def _number(value: float) -> str:
    value = float(value)
    return "nan" if math.isnan(value) else repr(value)


def read_run(csv_path: Path) -> FlightTrace:
    json_path = csv_path.with_suffix(".json")
    text = read_input_text(csv_path, "a run CSV", MAX_RUN_BYTES)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise UserFacingError(f"{csv_path} is not a run CSV ({exc})") from None
    if not rows or rows[0][:1] != ["time_s"]:
        raise UserFacingError(f"{csv_path} is not a run CSV: its header must start with time_s")
    header = rows[0]
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:] if row], dtype=float).reshape(
            -1, len(header)
        )
    except ValueError as exc:
        raise UserFacingError(f"{csv_path}: a row is not {len(header)} numbers ({exc})") from exc
    side: dict = {}
    if json_path.exists() or json_path.is_symlink():
        try:
            side = json.loads(read_input_text(json_path, "a run's side file", MAX_RUN_BYTES))
        except (ValueError, RecursionError) as exc:  # JSONDecodeError is a ValueError
            raise UserFacingError(f"{json_path}: not valid JSON ({exc})") from None
    if not isinstance(side, dict):
        raise UserFacingError(f"{json_path}: a run's side file is a JSON object")
    try:
        commands = [
            Command(
                time_s=float(c["time_s"]),
                kind=str(c["kind"]),
                target=tuple(math.nan if v is None else float(v) for v in c["target"])
                if c.get("target")
                else None,
                duration_s=float(c.get("duration_s", 0.0)),
                measure=c.get("measure", False) is True,
            )
            for c in side.get("commands", [])
        ]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise UserFacingError(f"{json_path}: a command is malformed ({type(exc).__name__}: {exc})") from None
    return FlightTrace(
        time_s=data[:, 0],
        columns={name: data[:, i] for i, name in enumerate(header) if i},
        commands=commands,
        controller=str(side.get("controller", "unknown")),
        failed=bool(side.get("failed", False)),
        failure=str(side.get("failure", "")),
        source=csv_path,
    )


def load_traces(paths: list[Path], position: str = "mocap") -> list[FlightTrace]:
    """Every run in ``paths`` (run CSVs, position-test CSVs, or directories holding them), in order."""
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            found = sorted(path.glob("*.csv"))
            if not found:
                raise UserFacingError(f"{path} holds no CSV files")
            files.extend(found)
        elif path.exists() or path.is_symlink():
            files.append(path)
        else:
            raise UserFacingError(f"{path} does not exist")
    for file in files:  # a FIFO, a device or a loop is refused here, before anything opens it
        check_input_file(file, "a run CSV", MAX_RUN_BYTES)
    return [read_position_test(f, position) if looks_like_position_test(f) else read_run(f) for f in files]
