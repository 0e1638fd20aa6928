#!/usr/bin/env python3
"""``make bench``: one JSON object with the deck's cost figures.

- rng: the default model's generator (the compiled-in blob's kind, as bench_step reports it).
- host_instructions_per_step: x86-64 instructions of one 3-axis ``snn::network_step`` on the default
  blob with its own generator, counted by callgrind (``--toggle-collect`` on the step and what it calls,
  so set-up is excluded), -O2. ``host_instructions_per_step_by_rng``: the same weights with each generator
  (``_mt19937`` and ``_ctrhash32s`` are kept as flat keys too).
- m7_instructions_per_step (and ``_by_rng``): Cortex-M7 (Thumb-2) instructions of the same step, counted
  under ``qemu-system-arm -M mps2-an500`` by m7/insn_count_plugin.c over the address ranges of every core
  function (``arm-none-eabi-nm -S``; so out-of-line helpers such as the assembly loops are included).
  All counts are differences of two runs (N2 - N1 steps) / (N2 - N1), so fixed costs cancel.
- m7_cxx_instructions_per_step_by_rng: the M7 step with the portable C++ loops instead of the assembly
  ones (m7_bench_cxx.elf, exact too): what the assembly saves.
- m7_fma: benchmarked only, never built for flight: the portable loops compiled with
  ``-ffp-contract=fast`` (fused multiply-add, m7_bench_fma.elf), default generator: its instructions per
  step, and over FLIP_STEPS steps of the bench input the hidden spikes that differ from the exact build's
  (``spike_flips`` out of the exact build's ``spikes``; ``first_flip_step``; ``outputs_equal``: the
  terms' checksum).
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

# Every function of the core's namespace (mangled names: _ZN3snn...) and the C library's block copies: what
# the step can call. Functions that run only at set-up (blob decoding, seeding) cancel in N2 - N1.
STEP_FUNCTIONS = re.compile(r"^(_ZN3snn|memcpy$|memset$|memmove$)")
N1, N2 = 200, 1200
FLIP_STEPS = 20000  # the FMA build's spike trains are compared over this many steps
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
    nm = subprocess.run(["arm-none-eabi-nm", "-S", str(elf)], capture_output=True, text=True, check=True)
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


def qemu_stdout(elf: Path, args: list[str]) -> str:
    semihosting = "enable=on,target=native," + ",".join(f"arg={a}" for a in ("bench", *args))
    out = subprocess.run(
        [
            "qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
            "-semihosting-config", semihosting,
            "-kernel", str(elf),
        ],
        capture_output=True, text=True, check=True, timeout=300,
    )  # fmt: skip
    return out.stdout


def host_per_step(binary: Path, rng: str) -> int:
    return round((callgrind_count(binary, rng, N2) - callgrind_count(binary, rng, N1)) / (N2 - N1))


def m7_per_step(elf: Path, plugin: Path, rng: str) -> int:
    return round((qemu_count(elf, plugin, rng, N2) - qemu_count(elf, plugin, rng, N1)) / (N2 - N1))


def spike_trains(elf: Path, rng: str) -> tuple[list[int], str]:
    """bench_step --spikes 1 over FLIP_STEPS steps under QEMU: one int per step (960 spike bits) and the
    checksum line."""
    lines = qemu_stdout(elf, ["--rng", rng, "--steps", str(FLIP_STEPS), "--spikes", "1"]).splitlines()
    if len(lines) != FLIP_STEPS + 1:
        raise SystemExit(f"bench: {elf} printed {len(lines)} lines, want {FLIP_STEPS + 1}")
    return [int(line, 16) for line in lines[:FLIP_STEPS]], lines[FLIP_STEPS]


def fma_figures(m7: Path, plugin: Path, rng: str) -> dict[str, object]:
    exact, exact_sum = spike_trains(m7 / "m7_bench.elf", rng)
    fused, fused_sum = spike_trains(m7 / "m7_bench_fma.elf", rng)
    # The trains are recorded through the loops' recording instantiation: it must compute what the
    # counted (non-recording) one does, or the flips would describe other code.
    plain = qemu_stdout(m7 / "m7_bench_fma.elf", ["--rng", rng, "--steps", str(FLIP_STEPS)])
    plain_sum = plain.splitlines()[-1]
    if plain_sum != fused_sum:
        raise SystemExit(
            f"bench: the FMA build records other outputs ({fused_sum}) than it computes ({plain_sum})"
        )
    flips = [bin(a ^ b).count("1") for a, b in zip(exact, fused, strict=True)]
    first = next((s for s, n in enumerate(flips) if n), None)
    return {
        "instructions_per_step": m7_per_step(m7 / "m7_bench_fma.elf", plugin, rng),
        "rng": rng,
        "steps": FLIP_STEPS,
        "spikes": sum(bin(a).count("1") for a in exact),
        "spike_flips": sum(flips),
        "first_flip_step": first,
        "outputs_equal": exact_sum == fused_sum,
    }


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
    plugin = m7 / "insn_count.so"
    default_rng = json.loads(
        subprocess.run(
            [str(host / "bench_step"), "--steps", "0"], capture_output=True, text=True, check=True
        ).stdout
    )["rng"]
    rngs = ("ctrhash32", "ctrhash32s", "mt19937")
    host_by_rng = {rng: host_per_step(host / "bench_step", rng) for rng in rngs}
    m7_by_rng = {rng: m7_per_step(m7 / "m7_bench.elf", plugin, rng) for rng in rngs}
    result: dict[str, object] = {
        "rng": default_rng,
        "host_instructions_per_step": host_by_rng[default_rng],
        "m7_instructions_per_step": m7_by_rng[default_rng],
        "host_instructions_per_step_by_rng": host_by_rng,
        "m7_instructions_per_step_by_rng": m7_by_rng,
        "host_instructions_per_step_mt19937": host_by_rng["mt19937"],
        "m7_instructions_per_step_mt19937": m7_by_rng["mt19937"],
        "host_instructions_per_step_ctrhash32s": host_by_rng["ctrhash32s"],
        "m7_instructions_per_step_ctrhash32s": m7_by_rng["ctrhash32s"],
        "m7_cxx_instructions_per_step_by_rng": {
            rng: m7_per_step(m7 / "m7_bench_cxx.elf", plugin, rng) for rng in rngs
        },
        "m7_fma": fma_figures(m7, plugin, default_rng),
    }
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
