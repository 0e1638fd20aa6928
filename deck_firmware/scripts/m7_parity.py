#!/usr/bin/env python3
"""``make qemu-test``: the Cortex-M7 build of deck_replay under QEMU (mps2-an500, semihosting) against the
host build on a deterministic synthetic wire input (rate sweeps with disarmed stretches, and 1200 steps of
saturating error that push the IWTA counters into their clamp), for the fixed test blob with each of the
three generators (ctrhash32, ctrhash32s, mt19937: each has its own M7 loops or draw source) and, with
--default-blob, the default model's blob. Exit 0 when both print the same bytes for every blob. The long
real-flight comparison is in tests/deck/test_deck_parity.py."""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent


def synthetic_lines(steps: int) -> list[str]:
    lines = []
    for s in range(steps):
        armed = not (s < 50 or 1000 <= s < 1040)
        sp = [round(3000 * math.sin(s / (40 + 17 * a))) for a in range(3)]
        m = [round(2500 * math.sin(s / (45 + 13 * a) + 0.3)) for a in range(3)]
        if 1100 <= s < 2300:  # a saturating constant error: drives the IWTA counters into their clamp
            sp, m = [3000, -3000, 3000], [0, 0, 0]
        lines.append(f"{int(not armed)} " + " ".join(str(v) for v in sp + m))
    return lines


def run_both(build: Path, blob: Path, inp: Path) -> tuple[bytes, bytes]:
    """deck_replay --wire on the host and as the M7 build under QEMU: their stdout bytes."""
    host = subprocess.run(
        [str(build / "host" / "deck_replay"), "--wire", str(blob), str(inp)], capture_output=True, check=True
    ).stdout
    m7 = subprocess.run(
        [
            "qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config",
            f"enable=on,target=native,arg=deck_replay,arg=--wire,arg={blob},arg={inp}",
            "-kernel", str(build / "m7" / "m7_replay.elf"),
        ],
        capture_output=True, check=True, timeout=300,
    ).stdout  # fmt: skip
    return host, m7


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--build", type=Path, default=Path("build"))
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--default-blob", type=Path, help="also compare on this blob (the default model's)")
    args = parser.parse_args()
    spec = importlib.util.spec_from_file_location("deck_blobgen", HERE / "deck_blobgen.py")
    blobgen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(blobgen)
    # Every generator through the M7's loops: the test blob as it is (ctrhash32) and re-kinded.
    blobs = {
        f"test blob, {kind.name.lower()}": blobgen.write_blob(replace(blobgen.test_params(), rng_kind=kind))
        for kind in (blobgen.RngKind.CTRHASH32, blobgen.RngKind.CTRHASH32S, blobgen.RngKind.MT19937)
    }
    if args.default_blob is not None:
        if not args.default_blob.is_file():
            print(f"qemu-test: no default blob at {args.default_blob}", file=sys.stderr)
            return 1
        blobs[f"default model {args.default_blob}"] = args.default_blob.read_bytes()
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        inp = Path(tmp) / "input.txt"
        inp.write_text("\n".join(synthetic_lines(args.steps)) + "\n")
        for name, data in blobs.items():
            blob = Path(tmp) / "blob.bin"
            blob.write_bytes(data)
            host, m7 = run_both(args.build, blob, inp)
            lines = m7.count(b"\n")
            if m7 != host or lines != args.steps:
                print(
                    f"qemu-test: M7 output differs from the host's ({lines} lines; {name})", file=sys.stderr
                )
                failed += 1
            else:
                print(f"qemu-test: Cortex-M7 and host outputs identical over {args.steps} steps ({name})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
