"""Writing outputs so that a failure never leaves a file that reads as valid: the one helper for it.

- ``check_output_file`` / ``check_output_dir`` run before any work: the target's directory exists (or can
  be created), is writable, is not on a read-only file system, and has room for what is about to be
  written when its size is known. A command that would fail at the end fails at the start instead.
- ``write_bytes_atomic`` writes through a temporary file in the same directory (a name unique to this
  writer), ``fsync``s it, renames it over the target with ``os.replace`` and ``fsync``s the directory. The
  target is either the old file or the complete new one, never half of either.
- Every ``OSError`` on the way (ENOSPC, EROFS, EDQUOT, EACCES, EIO) becomes one ``UserFacingError`` naming
  the file and the cause; the temporary file is removed.

The bytes go out with ``os.write`` on a raw descriptor, so a test can make the disk "full" by patching
``os.write`` alone.
"""

from __future__ import annotations

import errno
import os
import secrets
from collections.abc import Iterable
from pathlib import Path

from neurocf_common.errors import UserFacingError

_CAUSES = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EIO: "an I/O error",
}


def describe_os_error(exc: OSError) -> str:
    """A short cause for an ``OSError`` ("the disk is full", "the file system is read-only", ...)."""
    return _CAUSES.get(exc.errno, exc.strerror or str(exc))


def is_out_of_space(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def temporary_name(path: Path) -> Path:
    """A hidden sibling of ``path`` unique to one writer (pid and a random token)."""
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _existing_ancestor(path: Path) -> Path:
    current = path
    while not current.exists():
        if current.parent == current:
            break
        current = current.parent
    return current


def _check_directory(directory: Path, need_bytes: int, what: str) -> None:
    anchor = _existing_ancestor(directory)
    if not anchor.is_dir():
        raise UserFacingError(f"{directory}: cannot write {what}: {anchor} is not a directory")
    try:
        fs = os.statvfs(anchor)
    except OSError as exc:
        raise UserFacingError(f"{directory}: cannot write {what}: {describe_os_error(exc)}") from None
    if fs.f_flag & os.ST_RDONLY:
        raise UserFacingError(f"{directory}: cannot write {what}: the file system is read-only")
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise UserFacingError(f"{directory}: cannot write {what}: permission denied in {anchor}")
    free = fs.f_bavail * fs.f_frsize
    if need_bytes and free < need_bytes:
        raise UserFacingError(
            f"{directory}: cannot write {what}: it needs about {need_bytes} bytes, {free} are free"
        )
    if anchor == directory:  # a probe file: catches what statvfs and access() cannot see (quotas, ACLs)
        probe = temporary_name(directory / "probe")
        try:
            descriptor = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            os.close(descriptor)
            os.unlink(probe)
        except OSError as exc:
            raise UserFacingError(f"{directory}: cannot write {what}: {describe_os_error(exc)}") from None


def check_output_file(path: str | Path, what: str = "the output", need_bytes: int = 0) -> Path:
    """Fail fast: ``path`` can be written (its directory exists and is writable, it is not a directory)."""
    path = Path(path)
    if path.is_dir():
        raise UserFacingError(f"{path}: is a directory; {what} needs a file name")
    if not path.parent.is_dir():
        raise UserFacingError(f"{path.parent}: no such directory (for {what})")
    _check_directory(path.parent, need_bytes, what)
    return path


def check_output_dir(path: str | Path, what: str = "the output", need_bytes: int = 0) -> Path:
    """Fail fast: ``path`` is, or can be created as, a writable directory."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserFacingError(f"{path}: exists and is not a directory; {what} needs a directory")
    _check_directory(path, need_bytes, what)
    return path


def write_all(descriptor: int, data: bytes | memoryview) -> None:
    """``os.write`` until every byte is out (a short write is retried, an error raised)."""
    view = memoryview(data)
    while view:
        written = os.write(descriptor, view)
        view = view[written:]


def fsync_directory(directory: str | Path) -> None:
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def write_parts_atomic(path: str | Path, parts: Iterable[bytes], what: str | None = None) -> Path:
    """Write the concatenated ``parts`` to ``path`` atomically (module docstring); -> ``path``."""
    path = Path(path)
    what = what or "the file"
    if path.is_dir():
        raise UserFacingError(f"{path}: is a directory, not a file name for {what}")
    if not path.parent.is_dir():
        raise UserFacingError(f"{path.parent}: no such directory (for {what})")
    temporary = temporary_name(path)
    try:
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
        try:
            for part in parts:
                write_all(descriptor, part)
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
        os.replace(temporary, path)
        fsync_directory(path.parent)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise UserFacingError(
            f"{path}: cannot write {what}: {describe_os_error(exc)}; nothing was written there"
        ) from None
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_bytes_atomic(path: str | Path, data: bytes, what: str | None = None) -> Path:
    """``data`` to ``path``, complete or not at all (module docstring)."""
    return write_parts_atomic(path, (data,), what)


def write_text_atomic(path: str | Path, text: str, what: str | None = None) -> Path:
    """``text`` as UTF-8 to ``path``, complete or not at all."""
    return write_parts_atomic(path, (text.encode("utf-8"),), what)
