"""The deck's blob validation (C++) and ``training.snn.blob`` (Python) give the same verdict, status code
for status code, on mutated blobs (CRC fixed up so the intended check is reached); a blob the Python side
accepts but that does not have the deck's compiled shape is "wrong shape" on the deck."""

from __future__ import annotations

import random
import struct
import subprocess
import zlib

import numpy as np

from neurocf_common.errors import UserFacingError
from training.snn.blob import BlobError, validate_blob

COMPILED_UNITS = (80, 80, 160)


def deck_status(deck_host, path, tmp_path) -> int:
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    out = subprocess.run(
        [str(deck_host / "deck_replay"), str(path), str(empty)], capture_output=True, text=True
    )
    if out.returncode == 0:
        return 0
    assert "status" in out.stderr, out.stderr
    return int(out.stderr.rsplit("status", 1)[1].strip(" )\n"))


def python_status(blob: bytes) -> int:
    try:
        validate_blob(blob)
    except BlobError as exc:
        return int(exc.code)
    except UserFacingError:  # pragma: no cover - any other refusal would be a mismatch below
        return -1
    return 0


def mutations(rng: random.Random, blob: bytes):
    f32_offsets = range(64 + 24, len(blob) - 4, 4)
    for _ in range(120):
        b = bytearray(blob)
        kind = rng.randrange(6)
        if kind == 0:  # a header byte
            b[rng.randrange(4, 64)] = rng.randrange(256)
        elif kind == 1:  # a non-finite value
            off = rng.choice(f32_offsets)
            b[off : off + 4] = struct.pack("<f", rng.choice([np.inf, -np.inf, np.nan]))
        elif kind == 2:  # any float, anywhere in the parameters (decays, bounds, ...)
            off = rng.choice(f32_offsets)
            b[off : off + 4] = struct.pack("<f", rng.uniform(-2, 2))
        elif kind == 3:  # a pathway's reserved word
            b[64 + 20 + rng.randrange(4)] = rng.randrange(1, 256)
        elif kind == 4:  # truncated
            b = b[: rng.randrange(1, len(b))]
        else:  # n_units changed, consistently or not
            struct.pack_into("<3H", b, 22, *(rng.choice([78, 79, 80, 82, 160, 0]) for _ in range(3)))
        if kind != 4 and len(b) >= 68:
            b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
        yield bytes(b)


def test_deck_and_python_agree_on_every_verdict(deck_host, test_blob_path, tmp_path):
    rng = random.Random(4)
    seen = set()
    for k, blob in enumerate(mutations(rng, test_blob_path.read_bytes())):
        path = tmp_path / f"m{k}.bin"
        path.write_bytes(blob)
        deck, py = deck_status(deck_host, path, tmp_path), python_status(blob)
        units = struct.unpack_from("<3H", blob, 22) if len(blob) >= 28 else COMPILED_UNITS
        if deck == 18:  # wrong shape: the deck checks it before the values, Python has no compiled shape
            assert units != COMPILED_UNITS
            continue
        assert deck == py, f"mutation {k}: deck says {deck}, Python says {py}"
        seen.add(deck)
    # Many distinct checks were exercised, acceptance included.
    assert {0, 5, 7, 14, 15, 16} <= seen and len(seen) >= 9, seen
