"""Opening an input file safely: the one place every reader of a user's file goes through.

A path given on the command line, or named inside a file (a dataset manifest's ``chunk_file``), can be
anything: a FIFO that blocks the reader forever, ``/dev/zero`` that never ends, a directory, a symlink loop,
a file far larger than its format allows, or a name that leads out of the directory it belongs to. Each of
those is refused here with one line (a ``UserFacingError``) before a byte is read:

- ``check_input_file`` looks at the path with ``os.stat`` (which never opens it, so a FIFO cannot block)
  and refuses anything that is not a regular file, or a regular file larger than ``max_bytes``;
- ``read_input_bytes`` / ``read_input_text`` then open it without blocking (``O_NONBLOCK``), check again on
  the open descriptor (the path may have been swapped in between) and read at most ``max_bytes``, so a
  file that grows, or reports size 0 like those in /proc, is still bounded;
- ``read_input_text`` decodes strict UTF-8 and refuses UTF-16/UTF-32 (by their byte-order marks) and
  binary content (NUL bytes) with a line that says so;
- ``confined`` resolves a name found inside a file against the directory it belongs to and refuses a
  name that leads outside it (absolute, ``..``, or a symlink pointing out).
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from neurocf_common.errors import UserFacingError

KIB = 1 << 10
MIB = 1 << 20
GIB = 1 << 30

_UTF16_32_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe", "UTF-16"),
    (b"\xfe\xff", "UTF-16"),
)


def format_size(n_bytes: int) -> str:
    """Bytes as a short figure: 512 B, 3.2 KiB, 64.0 MiB, 4.0 GiB."""
    for unit, size in (("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n_bytes >= size:
            return f"{n_bytes / size:.1f} {unit}"
    return f"{n_bytes} B"


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _stat_error(path: Path, what: str, exc: OSError) -> UserFacingError:
    if exc.errno == errno.ENOENT:
        return UserFacingError(f"{path}: no such file ({what})")
    if exc.errno == errno.ELOOP:
        return UserFacingError(f"{path}: a symlink loop, not a file ({what})")
    return UserFacingError(f"{path}: cannot read {what}: {exc.strerror or exc}")


def _refuse_mode(path: Path, what: str, mode: int) -> None:
    if not stat.S_ISREG(mode):
        raise UserFacingError(f"{path}: is {_kind(mode)}; {what} must be a regular file")


def _refuse_size(path: Path, what: str, size: int, max_bytes: int | None) -> None:
    if max_bytes is not None and size > max_bytes:
        raise UserFacingError(
            f"{path}: {format_size(size)}, more than {what} can be ({format_size(max_bytes)} at most)"
        )


def check_input_file(path: str | Path, what: str, max_bytes: int | None = None) -> os.stat_result:
    """``os.stat`` of ``path`` if it is a regular file of at most ``max_bytes``; a one-line refusal
    otherwise. ``what`` names the input in the message ("a µSD log", "the dataset's chunk file")."""
    path = Path(path)
    try:
        info = os.stat(path)
    except OSError as exc:
        raise _stat_error(path, what, exc) from None
    _refuse_mode(path, what, info.st_mode)
    _refuse_size(path, what, info.st_size, max_bytes)
    return info


def read_input_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path`` (checked as in ``check_input_file``), never more than
    ``max_bytes`` of them: a file that is or grows larger is refused."""
    path = Path(path)
    check_input_file(path, what, max_bytes)
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise _stat_error(path, what, exc) from None
    try:
        info = os.fstat(descriptor)  # the file actually opened, in case the path changed since the stat
        _refuse_mode(path, what, info.st_mode)
        _refuse_size(path, what, info.st_size, max_bytes)
        parts, total = [], 0
        while total <= max_bytes:
            block = os.read(descriptor, min(8 * MIB, max_bytes + 1 - total))
            if not block:
                break
            parts.append(block)
            total += len(block)
    except OSError as exc:
        raise UserFacingError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    finally:
        os.close(descriptor)
    _refuse_size(path, what, total, max_bytes)
    return b"".join(parts)


def decode_text(data: bytes, path: str | Path, what: str) -> str:
    """Strict UTF-8 text; UTF-16/32 and binary content refused in one line naming the encoding."""
    for bom, name in _UTF16_32_BOMS:
        if data.startswith(bom):
            raise UserFacingError(f"{path}: {what} is {name} text; save it as UTF-8")
    if b"\0" in data:
        offset = data.index(b"\0")
        raise UserFacingError(f"{path}: {what} is binary, not text (a NUL byte at offset {offset})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserFacingError(
            f"{path}: {what} is not UTF-8 text (undecodable byte at offset {exc.start}); save it as UTF-8"
        ) from None
    return text.removeprefix("\ufeff")


def read_input_text(path: str | Path, what: str, max_bytes: int = 4 * MIB) -> str:
    """``read_input_bytes`` decoded as strict UTF-8 (see ``decode_text``)."""
    return decode_text(read_input_bytes(path, what, max_bytes), path, what)


def confined(directory: str | Path, name: object, what: str) -> Path:
    """``directory / name`` for a ``name`` read from a file, refused unless it is a relative path that
    stays inside ``directory`` once every symlink is resolved."""
    directory = Path(directory)
    if not isinstance(name, str) or not name or "\0" in name:
        raise UserFacingError(f"{directory}: {what} {name!r} is not a file name")
    relative = Path(name)
    if relative.is_absolute() or ".." in relative.parts:
        raise UserFacingError(f"{directory}: {what} {name!r} points outside the directory; refused")
    candidate = directory / relative
    try:
        root = directory.resolve(strict=True)
        resolved = candidate.resolve(strict=False)
    except RuntimeError:  # Python 3.11 and 3.12 report a symlink loop so
        raise UserFacingError(f"{candidate}: a symlink loop, not a file ({what})") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise UserFacingError(f"{candidate}: a symlink loop, not a file ({what})") from None
        raise UserFacingError(f"{candidate}: cannot resolve {what}: {exc.strerror or exc}") from None
    if not resolved.is_relative_to(root):
        raise UserFacingError(
            f"{directory}: {what} {name!r} leads outside the directory (to {resolved}); refused"
        )
    return candidate
