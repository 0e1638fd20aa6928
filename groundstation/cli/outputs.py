"""Outputs fail fast: a command that will write into a directory checks that it can, before it connects,
flies or trains, so finished work is never lost at the end to a typo'd, read-only or full output."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from neurocf_common.errors import UserFacingError


def require_writable_dir(path: Path, what: str) -> None:
    """Refuse, in one line naming ``what`` (the option) and the reason, an output directory that cannot
    be written: one that is a file, or whose nearest existing ancestor (itself, when it exists) does not
    take a probe file. Nothing is created: a command refused later for other reasons leaves no trace."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserFacingError(f"{what} {path}: exists and is not a directory; choose another")
    existing = path
    while not existing.exists() and existing.parent != existing:
        existing = existing.parent
    if not existing.is_dir():
        raise UserFacingError(f"{what} {path}: {existing} is not a directory; choose another output")
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".write-probe-") as probe:
            probe.write(b"\0" * 4096)  # a block: a full file system refuses it
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as exc:
        raise UserFacingError(
            f"{what} {path}: cannot write there ({exc.strerror or exc}); choose a writable directory"
        ) from exc
