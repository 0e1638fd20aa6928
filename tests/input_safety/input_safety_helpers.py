"""Helpers for the input-safety tests (a plain module: tests/input_safety is on sys.path under pytest).

``run_cli`` calls ``groundstation.cli.main`` in this process (a subprocess per case would import torch
each time) with stdout and stderr captured and a timeout: SIGALRM interrupts a blocking open or read, so
a reader that would hang on a FIFO fails the case instead of the suite.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import os
import signal
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from training.data.usdlog import fixed_frequency_event, write_usdlog

USD_VARIABLES = [
    ("gyro.x", "f"),
    ("gyro.y", "f"),
    ("gyro.z", "f"),
    ("controller.rollRate", "f"),
    ("controller.pitchRate", "f"),
    ("controller.yawRate", "f"),
]


class CaseTimeout(Exception):
    """A CLI case ran past its timeout (a hang)."""


@dataclass(frozen=True)
class CliResult:
    code: int | None  # None: the case raised (see ``exception``) or timed out
    out: str
    err: str
    exception: BaseException | None = None
    timed_out: bool = False

    @property
    def traceback_shown(self) -> bool:
        return self.exception is not None or "Traceback (most recent call last)" in self.err


def run_cli(argv: Sequence[str], timeout_s: float = 30.0) -> CliResult:
    """``main(argv)`` in process: its exit code and output; an escaping exception is kept, not raised."""
    from groundstation.cli import main

    out, err = io.StringIO(), io.StringIO()

    def expire(_signum, _frame):
        raise CaseTimeout(f"{' '.join(argv)} ran over {timeout_s} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in argv])
            except CaseTimeout as exc:
                return CliResult(None, out.getvalue(), err.getvalue(), exc, timed_out=True)
            except SystemExit as exc:  # argparse usage errors
                code = exc.code if isinstance(exc.code, int) else 2
            except BaseException as exc:  # noqa: BLE001 - any escape is what the fuzz test looks for
                return CliResult(None, out.getvalue(), err.getvalue(), exc)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return CliResult(code, out.getvalue(), err.getvalue())


def usd_columns(n: int, period_us: int = 2000, start_us: int = 1_000_000) -> dict[str, np.ndarray]:
    index = np.arange(n)
    columns = {"timestamp_us": start_us + index.astype(np.int64) * period_us}
    for k, (name, _) in enumerate(USD_VARIABLES):
        columns[name] = (np.sin(index * 0.01 + k) * 40).astype(np.float32)
    return columns


def write_small_usdlog(path: Path, n: int = 600) -> Path:
    """A real usdlog (version 2, fixedFrequency at 500 Hz, CRC trailer) of ``n`` records."""
    event = fixed_frequency_event(USD_VARIABLES)
    write_usdlog(path, [event], {event.name: usd_columns(n)})
    return path


def make_fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def tree_state(root: Path, skip: Sequence[Path] = ()) -> dict[str, tuple]:
    """Every entry under ``root`` (not following symlinks, not opening special files) with its kind, size
    and, for regular files, sha256: two states compare equal when nothing outside ``skip`` changed."""
    skip = [Path(s) for s in skip]
    state = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            if any(path == s or s in path.parents for s in skip):
                continue
            info = os.lstat(path)
            entry: tuple = (info.st_mode >> 12, info.st_size)
            if os.path.isfile(path) and not os.path.islink(path):
                entry += (hashlib.sha256(path.read_bytes()).hexdigest(),)
            elif os.path.islink(path):
                entry += (os.readlink(path),)
            state[str(path.relative_to(root))] = entry
    return state


@contextlib.contextmanager
def full_disk(after_bytes: int = 0, error: int = errno.ENOSPC):
    """Make ``os.write`` fail with ENOSPC (or ``error``) once ``after_bytes`` bytes went out: the lowest
    layer the project's writers use (neurocf_common.atomic and DatasetWriter write through it)."""
    real_write = os.write
    budget = {"left": after_bytes}

    def write(descriptor, data):
        if budget["left"] <= 0:
            raise OSError(error, os.strerror(error))
        view = memoryview(data)[: budget["left"]]
        written = real_write(descriptor, view)
        budget["left"] -= written
        return written

    os.write = write
    try:
        yield budget
    finally:
        os.write = real_write
