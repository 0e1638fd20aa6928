"""The deck's weight store on the real littlefs, as the Teensy runs it.

``build/host/store_trace`` records the exact file calls the C++ ``WeightStore`` makes (deck::Hal's
file_create, file_append, ...). This module replays them through littlefs-python (the littlefs C library)
the way the Teensy board file and PJRC's LittleFS library turn each into littlefs calls, on a flash with
``LittleFS_Program``'s configuration, and counts every block erase and program. It also replays the
sequence the board file used before (two NOR-image slot files, 0xFF pre-fill, one open + read-modify-
write + close per chunk) as the baseline.

    python deck_firmware/scripts/littlefs_store.py TRACE.jsonl [BLOB]

prints one JSON object: erases, programs and programmed bytes per upload, before and after, for each
geometry (the Teensy 4.0's 32 KB blocks, and 4 KB sectors).

What the Teensy library does per call (PaulStoffregen/LittleFS 8c2bada, src/LittleFS.h):
  open(path, FILE_WRITE_BEGIN)  lfs_file_open(RDWR | CREAT), then getattr 'c' and, when absent, setattr
                                'c', then setattr 'm' (creation and modification times)
  open(path, FILE_READ)         lfs_stat, lfs_file_open(RDONLY); File::close -> lfs_file_close
  exists                        lfs_stat
  rename                        lfs_rename, then setattr 'm' on the new name
  remove                        lfs_remove
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import littlefs
from littlefs import LittleFSError, lfs

# LittleFS_Program::begin for the Teensy 4.0 (LittleFS.cpp): 128-byte read, program and cache units,
# SECTOR_SIZE 32768 blocks (erased with the W25Q16JV's 32 KB block erase), block_cycles 800.
TEENSY40_BLOCK = 32768
SECTOR_BLOCK = 4096  # the 4 KB sector geometry (the Teensy library's, before it moved to 32 KB blocks)
FS_BYTES = 512 * 1024  # kFsBytes in teensy/src/main.cpp
RDWR_CREAT = lfs.LFSFileFlag.rdwr | lfs.LFSFileFlag.creat
RDONLY = lfs.LFSFileFlag.rdonly
NOW = (1_800_000_000).to_bytes(4, "little")  # Teensy3Clock.get(): the time attributes' value


@dataclass
class Counts:
    erases: int = 0
    programs: int = 0
    prog_bytes: int = 0

    def minus(self, other: Counts) -> Counts:
        return Counts(self.erases - other.erases, self.programs - other.programs,
                      self.prog_bytes - other.prog_bytes)  # fmt: skip


@dataclass
class FlashOp:
    """One block erase or program, with the image as it was just before it (for power cuts)."""

    kind: str  # "erase" or "prog"
    block: int
    off: int
    data: bytes
    before: bytes


class Flash:
    """NOR flash behind littlefs: erase sets a block to 0xFF, program only clears bits; every op counted."""

    def __init__(self, block_size: int, size: int = FS_BYTES, image: bytes | None = None) -> None:
        self.block_size = block_size
        self.buffer = bytearray(image) if image is not None else bytearray(b"\xff" * size)
        self.counts = Counts()
        self.record: list[FlashOp] | None = None  # when a list, every op is appended with its "before"

    # littlefs-python's context interface
    def read(self, cfg, block: int, off: int, size: int) -> bytearray:
        start = block * self.block_size + off
        return self.buffer[start : start + size]

    def prog(self, cfg, block: int, off: int, data: bytes) -> int:
        if self.record is not None:
            self.record.append(FlashOp("prog", block, off, bytes(data), bytes(self.buffer)))
        start = block * self.block_size + off
        for i, b in enumerate(data):
            self.buffer[start + i] &= b
        self.counts.programs += 1
        self.counts.prog_bytes += len(data)
        return 0

    def erase(self, cfg, block: int) -> int:
        if self.record is not None:
            self.record.append(FlashOp("erase", block, 0, b"", bytes(self.buffer)))
        start = block * self.block_size
        self.buffer[start : start + self.block_size] = b"\xff" * self.block_size
        self.counts.erases += 1
        return 0

    def sync(self, cfg) -> int:
        return 0


def teensy_config(flash: Flash) -> lfs.LFSConfig:
    return lfs.LFSConfig(
        context=flash, block_size=flash.block_size, block_count=len(flash.buffer) // flash.block_size,
        read_size=128, prog_size=128, block_cycles=800, cache_size=128, lookahead_size=128,
        disk_version=0x00020000,  # the on-disk format the Teensy's bundled littlefs writes
    )  # fmt: skip


class MountFailed(Exception):
    """The file system does not mount: LittleFS_Program::begin would format it (the weights gone)."""


@dataclass
class TeensyFs:
    """The board file's file calls (deck::Hal) on PJRC's LittleFS, on the real littlefs."""

    flash: Flash
    fs: lfs.LFSFilesystem = field(default_factory=lfs.LFSFilesystem)
    writing: object = None
    formatted: bool = False

    def __post_init__(self) -> None:
        self.cfg = teensy_config(self.flash)

    def begin(self, allow_format: bool = True) -> None:
        """LittleFS_Program::begin: mount, and on failure format and mount again."""
        try:
            lfs.mount(self.fs, self.cfg)
        except LittleFSError as e:
            if not allow_format:
                raise MountFailed(str(e)) from e
            lfs.format(self.fs, self.cfg)
            lfs.mount(self.fs, self.cfg)
            self.formatted = True

    def _exists(self, path: str) -> bool:
        try:
            lfs.stat(self.fs, path)
            return True
        except LittleFSError:
            return False

    def _open_write_begin(self, path: str):
        fh = lfs.file_open(self.fs, path, RDWR_CREAT)
        try:
            have_c = len(lfs.getattr(self.fs, path, ord("c"))) == 4
        except LittleFSError:
            have_c = False
        if not have_c:
            lfs.setattr(self.fs, path, ord("c"), NOW)
        lfs.setattr(self.fs, path, ord("m"), NOW)
        return fh

    def _open_read(self, path: str):
        if not self._exists(path):
            return None
        return lfs.file_open(self.fs, path, RDONLY)

    # deck::Hal, as teensy/src/main.cpp implements it
    def file_create(self, path: str) -> bool:
        self.file_close()
        self.file_remove_quiet(path)
        self.writing = self._open_write_begin(path)
        return True

    def file_append(self, data: bytes) -> bool:
        return lfs.file_write(self.fs, self.writing, data) == len(data)

    def file_close(self) -> bool:
        if self.writing is not None:
            lfs.file_close(self.fs, self.writing)
            self.writing = None
        return True

    def file_size(self, path: str) -> int:
        if not self._exists(path):
            return -1
        fh = self._open_read(path)
        n = lfs.file_size(self.fs, fh)
        lfs.file_close(self.fs, fh)
        return n

    def file_read(self, path: str, offset: int, length: int) -> bytes | None:
        fh = self._open_read(path)
        if fh is None:
            return None
        lfs.file_seek(self.fs, fh, offset, 0)
        data = lfs.file_read(self.fs, fh, length)
        lfs.file_close(self.fs, fh)
        return data if len(data) == length else None

    def file_rename(self, src: str, dst: str) -> bool:
        lfs.rename(self.fs, src, dst)
        lfs.setattr(self.fs, dst, ord("m"), NOW)
        return True

    def file_remove_quiet(self, path: str) -> None:
        try:
            lfs.remove(self.fs, path)
        except LittleFSError:
            pass

    def file_remove(self, path: str) -> bool:
        self.file_remove_quiet(path)
        return not self._exists(path)

    def read_all(self, path: str) -> bytes | None:
        n = self.file_size(path)
        return None if n < 0 else self.file_read(path, 0, n)


def load_trace(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def replay(events: list[dict], fs: TeensyFs, on_mark=None) -> None:
    """Runs the recorded calls on ``fs``; a read or size that differs from the recording is an error."""
    for ev in events:
        if "mark" in ev:
            if on_mark is not None:
                on_mark(ev)
            continue
        op = ev["op"]
        if op == "create":
            fs.file_create(ev["path"])
        elif op == "append":
            assert fs.file_append(bytes.fromhex(ev["data"]))
        elif op == "close":
            fs.file_close()
        elif op == "size":
            got = fs.file_size(ev["path"])
            assert got == ev["result"], (ev, got)
        elif op == "read":
            got = fs.file_read(ev["path"], ev["offset"], ev["len"])
            assert (got is not None) == ev["ok"] and (got is None or got.hex() == ev["data"]), ev["path"]
        elif op == "rename":
            assert fs.file_rename(ev["from"], ev["to"])
        elif op == "remove":
            assert fs.file_remove(ev["path"])
        else:
            raise ValueError(f"unknown call {op!r} in the trace")


def split_uploads(events: list[dict]) -> tuple[list[dict], list[list[dict]]]:
    """(calls before the first upload, [calls of upload 1 up to its commit, ...]) -- boots excluded."""
    head: list[dict] = []
    uploads: list[list[dict]] = []
    current = head
    for ev in events:
        if ev.get("mark") == "upload":
            uploads.append([])
            current = uploads[-1]
        elif ev.get("mark") in ("committed", "boot"):
            current = []  # the boot reads after a commit are not part of the upload
        else:
            current.append(ev)
    return head, uploads


def legacy_upload(fs: TeensyFs, blob: bytes, slot: int = 0, chunk: int = 1008) -> None:
    """The board file's previous sequence for one upload into slot file /slotN.bin (NOR image of 36 864 B):
    flash_erase (remove, create, 0xFF in 256-byte writes), a read-modify-write open/seek/read/seek/write/
    close per chunk at the chunk's offset, the read-back, then the 20-byte header the same way."""
    slot_bytes, header = 36864, 64
    path = f"/slot{slot}.bin"

    def program(offset: int, data: bytes) -> None:
        fh = fs._open_write_begin(path)
        for i in range(0, len(data), 256):
            piece = data[i : i + 256]
            lfs.file_seek(fs.fs, fh, offset + i, 0)
            old = lfs.file_read(fs.fs, fh, len(piece))
            lfs.file_seek(fs.fs, fh, offset + i, 0)
            lfs.file_write(fs.fs, fh, bytes(a & b for a, b in zip(old, piece, strict=True)))
        lfs.file_close(fs.fs, fh)

    fs.file_remove_quiet(path)
    fh = fs._open_write_begin(path)
    for _ in range(slot_bytes // 256):
        lfs.file_write(fs.fs, fh, b"\xff" * 256)
    lfs.file_close(fs.fs, fh)
    for off in range(0, len(blob), chunk):
        program(header + off, blob[off : off + chunk])
    for off in range(0, len(blob), 256):
        fs.file_read(path, header + off, min(256, len(blob) - off))
    program(0, b"DKSL" + bytes(16))


def measure(events: list[dict], block_size: int) -> dict:
    """Erases and programs per upload of the trace, after (the recorded store) and before (legacy)."""
    head, uploads = split_uploads(events)
    flash = Flash(block_size)
    fs = TeensyFs(flash)
    fs.begin()
    replay(head, fs)
    after = []
    for calls in uploads:
        start = Counts(**flash.counts.__dict__)
        replay(calls, fs)
        after.append(flash.counts.minus(start).__dict__)
    blob_len = len(bytes.fromhex(next(e for e in events if e.get("mark") == "committed")["stored"])) - 64
    legacy_flash = Flash(block_size)
    legacy = TeensyFs(legacy_flash)
    legacy.begin()
    before = []
    for n in range(len(uploads)):
        start = Counts(**legacy_flash.counts.__dict__)
        legacy_upload(legacy, bytes([n + 1]) * blob_len, slot=n % 2)
        before.append(legacy_flash.counts.minus(start).__dict__)
    return {"block_size": block_size, "blob_bytes": blob_len, "after": after, "before": before}


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: littlefs_store.py TRACE.jsonl  (from build/host/store_trace BLOB)", file=sys.stderr)
        return 2
    events = load_trace(Path(argv[0]))
    print(json.dumps({
        "littlefs": ".".join(map(str, littlefs.__LFS_VERSION__)), "littlefs_python": littlefs.__version__,
        "geometries": [measure(events, b) for b in (TEENSY40_BLOCK, SECTOR_BLOCK)],
    }))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
