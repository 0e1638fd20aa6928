#!/usr/bin/env python3
"""``make qemu-test``: the Cortex-M7 build of deck_replay under QEMU (mps2-an500, semihosting) against the
host build, on the compiled-in default blob and a deterministic synthetic wire input: rate sweeps with
disarmed stretches, and 1200 steps of saturating error that push the IWTA counters into their clamp.
Exit 0 when both print the same bytes. The long real-flight comparison is in
tests/deck/test_deck_parity.py."""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--build", type=Path, default=Path("build"))
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    spec = importlib.util.spec_from_file_location("deck_blobgen", HERE / "deck_blobgen.py")
    blobgen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(blobgen)
    with tempfile.TemporaryDirectory() as tmp:
        blob = Path(tmp) / "test.bin"
        blob.write_bytes(blobgen.test_blob())
        inp = Path(tmp) / "input.txt"
        inp.write_text("\n".join(synthetic_lines(args.steps)) + "\n")
        host = subprocess.run(
            [str(args.build / "host" / "deck_replay"), "--wire", str(blob), str(inp)],
            capture_output=True,
            check=True,
        ).stdout
        m7 = subprocess.run(
            [
                "qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
                "-semihosting-config",
                f"enable=on,target=native,arg=deck_replay,arg=--wire,arg={blob},arg={inp}",
                "-kernel", str(args.build / "m7" / "m7_replay.elf"),
            ],
            capture_output=True, check=True, timeout=300,
        ).stdout  # fmt: skip
    lines = m7.count(b"\n")
    if m7 != host or lines != args.steps:
        print(f"qemu-test: M7 output differs from the host's ({lines} lines)", file=sys.stderr)
        return 1
    print(f"qemu-test: Cortex-M7 and host outputs identical over {args.steps} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
