"""Reader for the authors' position-test logs (crazyflie-suite ``*_hover.csv``, 100 Hz radio logs).

Format: a header line, then one row per attitude-block callback, fields separated by ``", "``:
``timeTick`` (ms since boot), ``roll pitch yaw``, ``gyroX..Z``, ``accX..Z``, ``stateX..Z``,
``target_x..z``, ``otX..Z`` (motion capture), ``otRoll otPitch otYaw``, ``kalX..Z``. Known defects, all
handled here: the first row holds zeros for blocks not yet received (dropped), the last line is usually
truncated (dropped, with a note), other columns are sample-and-hold.

The logs hold no commands. ``infer_commands`` recovers them from the target, which the high-level
commander moves smoothly from the previous target to the new one over the command's duration: a command
starts at the last sample before the target leaves its previous value and lasts until it stops moving.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from groundstation.flight.trace import Command, FlightTrace
from neurocf_common.errors import UserFacingError

SEPARATOR = ", "
REQUIRED = ("timeTick", "target_x", "target_y", "target_z", "otX", "otY", "otZ")
POSITION_SOURCES = {
    "mocap": ("otX", "otY", "otZ"),
    "onboard": ("stateX", "stateY", "stateZ"),
    "kalman": ("kalX", "kalY", "kalZ"),
}
RENAMES = {
    "roll": "roll",
    "pitch": "pitch",
    "yaw": "yaw",
    "gyroX": "roll_rate",
    "gyroY": "pitch_rate",
    "gyroZ": "yaw_rate",
    "target_x": "target_x",
    "target_y": "target_y",
    "target_z": "target_z",
}
MOVING_EPS_M = 1e-6  # the target is held exactly between commands; float32 noise stays far below this
MAX_GAP_S = 0.1  # sample-and-hold repeats inside one ramp are not the end of the command
GROUND_Z_M = 0.02


def looks_like_position_test(path: Path) -> bool:
    try:
        with path.open("r", encoding="utf-8", errors="replace") as stream:
            header = stream.readline()
    except OSError:
        return False
    return header.startswith("timeTick" + SEPARATOR) and "otX" in header


def read_position_test(path: Path, position: str = "mocap") -> FlightTrace:
    """The log at ``path`` as a FlightTrace; ``x, y, z`` come from ``position`` (mocap, onboard, kalman)."""
    if position not in POSITION_SOURCES:
        raise UserFacingError(
            f"unknown position source {position!r}; choose one of {', '.join(POSITION_SOURCES)}"
        )
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise UserFacingError(f"cannot read {path}: {exc.strerror}") from exc
    if not lines:
        raise UserFacingError(f"{path} is empty: expected a position-test CSV with a header line")
    header = lines[0].split(SEPARATOR)
    missing = [name for name in REQUIRED if name not in header]
    if missing:
        raise UserFacingError(f"{path} is not a position-test CSV: header lacks {', '.join(missing)}")
    rows = []
    for number, line in enumerate(lines[2:], start=3):  # line 2 is the zero row of blocks not yet received
        fields = line.split(SEPARATOR)
        if len(fields) != len(header):
            if number == len(lines):
                continue  # the logger's truncated last line
            raise UserFacingError(f"{path} line {number}: {len(fields)} fields, header has {len(header)}")
        try:
            rows.append([float(value) for value in fields])
        except ValueError as exc:
            raise UserFacingError(f"{path} line {number}: {exc}") from exc
    if len(rows) < 2:
        raise UserFacingError(f"{path} holds fewer than two complete rows")
    data = np.asarray(rows)
    index = {name: i for i, name in enumerate(header)}
    time_s = (data[:, index["timeTick"]] - data[0, index["timeTick"]]) / 1000.0
    if np.any(np.diff(time_s) < 0):
        raise UserFacingError(f"{path}: timeTick goes backwards")
    columns = {new: data[:, index[old]] for old, new in RENAMES.items() if old in index}
    for source, names in POSITION_SOURCES.items():
        for axis, name in zip("xyz", names, strict=True):
            if name in index:
                columns[f"{source}_{axis}"] = data[:, index[name]]
    for axis, name in zip("xyz", POSITION_SOURCES[position], strict=True):
        columns[axis] = data[:, index[name]]
    target = np.column_stack([columns["target_x"], columns["target_y"], columns["target_z"]])
    name = path.name.lower()
    controller = "snn" if name.startswith("snn") else "pid" if name.startswith("pid") else "unknown"
    return FlightTrace(
        time_s=time_s,
        columns=columns,
        commands=infer_commands(time_s, target),
        controller=controller,
        source=path,
    )


def infer_commands(time_s: np.ndarray, target: np.ndarray) -> list[Command]:
    """Commands recovered from a (N, 3) target trace: one per run of motion of the target.

    A sample i is moving when any axis of the target differs from sample i-1 by more than
    ``MOVING_EPS_M``. Runs of moving samples closer than ``MAX_GAP_S`` merge. A run from sample a to b is
    a command sent at ``time_s[a-1]`` with duration ``time_s[b] - time_s[a-1]`` and target
    ``target[b]``; it is a takeoff when z starts on the ground, a land when it ends there, else a go_to.
    """
    if len(time_s) < 2:
        return []
    step = np.max(np.abs(np.diff(target, axis=0)), axis=1)
    moving = np.flatnonzero(step > MOVING_EPS_M) + 1
    if moving.size == 0:
        return []
    runs: list[list[int]] = [[int(moving[0]), int(moving[0])]]
    for i in moving[1:]:
        if time_s[i] - time_s[runs[-1][1]] <= MAX_GAP_S:
            runs[-1][1] = int(i)
        else:
            runs.append([int(i), int(i)])
    commands = []
    for first, last in runs:
        start = first - 1
        z0, z1 = target[start, 2], target[last, 2]
        kind = "takeoff" if z0 < GROUND_Z_M <= z1 else "land" if z1 < GROUND_Z_M <= z0 else "go_to"
        commands.append(
            Command(
                time_s=float(time_s[start]),
                kind=kind,
                target=tuple(float(v) for v in target[last]),
                duration_s=float(time_s[last] - time_s[start]),
            )
        )
    return commands
