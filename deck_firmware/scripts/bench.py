#!/usr/bin/env python3
"""``make bench``: one JSON object with the deck's cost figures.

- host_instructions_per_step: x86-64 instructions of one 3-axis ``snn::network_step`` (ctrhash32, the
  default blob), counted by callgrind (``--toggle-collect`` on the step, so set-up is excluded), -O2.
  The ``_mt19937`` variant runs the same weights with the authors' generator.
- m7_instructions_per_step: Cortex-M7 (Thumb-2) instructions of the same step, counted under
  ``qemu-system-arm -M mps2-an500`` by m7/insn_count_plugin.c over the address ranges of the step's
  functions (from ``arm-none-eabi-nm -S``).
  Both are differences of two runs (N2 - N1 steps) / (N2 - N1), so fixed costs cancel.
- flash_bytes / ram_bytes: m7_footprint.elf (the app, core, default blob and a 30.7 s flight log; not the
  Teensyduino core): text + data, and data + bss; ram_log_bytes is the log's share (RAM2 on the Teensy).
- baud, wire_us_per_exchange: 460 800 baud 8N1 (10 bit times per byte): request 18 B then reply 24 B, the
  serial latency of one exchange (plus the step). The lines are full duplex, so the load of the busier
  (reply) line is 24 B per period: reply_line_fraction_500hz / _1khz.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

STEP_FUNCTIONS = re.compile(
    r"snn::(network_step|rng_fill_step|mt_next|mt_twist|ctrhash_mix"
    r"|\(anonymous namespace\)::(pathway_step|scaled_input|step_axes|step_with_draws))"
)
N1, N2 = 200, 1200
BAUD = 460800
REQUEST_LEN, REPLY_LEN = 18, 24


def callgrind_count(binary: Path, rng: str, steps: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [
                "valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out",
                "--toggle-collect=snn::network_step*", str(binary), "--rng", rng, "--steps", str(steps),
            ],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
    match = re.search(r"Collected\s*:\s*(\d+)", out.stderr)
    if not match:
        raise SystemExit(f"bench: no callgrind count in:\n{out.stderr}")
    return int(match.group(1))


def step_ranges(elf: Path) -> str:
    nm = subprocess.run(
        ["arm-none-eabi-nm", "-S", "-C", str(elf)], capture_output=True, text=True, check=True
    )
    ranges = []
    for line in nm.stdout.splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "tTwW" and STEP_FUNCTIONS.search(parts[3]):
            start, size = int(parts[0], 16) & ~1, int(parts[1], 16)
            ranges.append(f"0x{start:x}-0x{start + size:x}")
    if not ranges:
        raise SystemExit(f"bench: no step functions found in {elf}")
    return ":".join(ranges)


def qemu_count(elf: Path, plugin: Path, rng: str, steps: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out_file = Path(tmp) / "count.txt"
        subprocess.run(
            [
                "qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
                "-semihosting-config",
                f"enable=on,target=native,arg=bench,arg=--rng,arg={rng},arg=--steps,arg={steps}",
                "-plugin", f"{plugin},ranges={step_ranges(elf)},out={out_file}", "-kernel", str(elf),
            ],
            capture_output=True, text=True, check=True, timeout=300,
        )  # fmt: skip
        return int(out_file.read_text())


def elf_size(elf: Path) -> dict[str, int]:
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True)
    sections = {}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sections[parts[0]] = int(parts[1])
    return sections


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--build", type=Path, default=Path("build"))
    args = parser.parse_args()
    host, m7 = args.build / "host", args.build / "m7"
    result: dict[str, object] = {}
    for rng in ("ctrhash32", "mt19937", "ctrhash32s"):
        suffix = "" if rng == "ctrhash32" else f"_{rng}"
        host_per = (
            callgrind_count(host / "bench_step", rng, N2) - callgrind_count(host / "bench_step", rng, N1)
        ) / (N2 - N1)
        m7_per = (
            qemu_count(m7 / "m7_bench.elf", m7 / "insn_count.so", rng, N2)
            - qemu_count(m7 / "m7_bench.elf", m7 / "insn_count.so", rng, N1)
        ) / (N2 - N1)
        result[f"host_instructions_per_step{suffix}"] = round(host_per)
        result[f"m7_instructions_per_step{suffix}"] = round(m7_per)
    sections = elf_size(m7 / "m7_footprint.elf")
    flash_sections = (
        ".text",
        ".ARM.extab",
        ".ARM.exidx",
        ".preinit_array",
        ".init_array",
        ".fini_array",
        ".data",
    )
    result["flash_bytes"] = sum(sections.get(name, 0) for name in flash_sections)
    result["ram_bytes"] = sections.get(".data", 0) + sections.get(".bss", 0)
    result["ram_log_bytes"] = 15360 * 32
    result["baud"] = BAUD
    result["wire_us_per_exchange"] = round((REQUEST_LEN + REPLY_LEN) * 10 / BAUD * 1e6, 1)
    # UART is full duplex: each direction has its own line; the reply's line is the busier one.
    result["reply_line_fraction_500hz"] = round(REPLY_LEN * 10 / BAUD / 0.002, 3)
    result["reply_line_fraction_1khz"] = round(REPLY_LEN * 10 / BAUD / 0.001, 3)
    result["goals"] = {"host_instructions_per_step": 50000, "m7_instructions_per_step": 30000}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
