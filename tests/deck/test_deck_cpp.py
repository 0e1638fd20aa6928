"""The C++ unit tests (``make -C deck_firmware test``: core, blob, app, fuzzing of the four parsers) and
the Teensy board file's compile check, driven from pytest."""

from __future__ import annotations

import json
import re
import subprocess

from deck_test_helpers import DECK_DIR


def test_cpp_unit_tests_pass(deck_host):
    out = subprocess.run([str(deck_host / "unit_tests")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert re.search(r"(\d+) tests, 0 failed checks", out.stdout)
    assert int(re.search(r"(\d+) tests", out.stdout).group(1)) >= 20


def test_cpp_fuzz_covers_a_million_frames_without_detectable_false_accepts(deck_host):
    out = subprocess.run([str(deck_host / "unit_tests"), "fuzz"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    totals = [int(n) for n in re.findall(r"fuzz .*?: (\d+) mutated frames", out.stdout)]
    assert len(totals) == 4 and sum(totals) >= 1_000_000
    detectable = ("1-3 bit flips", "burst", "truncation", "wrong version/type/length")
    for line in out.stdout.splitlines():
        if any(line.strip().startswith(name) for name in detectable):
            assert re.search(r"trials,\s+0 false accepts", line), line
    # The measured rate for random corruption is printed beside its theoretical value.
    assert re.search(r"random multi-byte .* \(rate [\d.e-]+, theory 2\^-16", out.stdout)


def test_teensy_board_file_compiles_against_standins():
    out = subprocess.run(["make", "-s", "-C", str(DECK_DIR), "teensy-check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "compiles against the stand-ins" in out.stdout


def test_compiled_in_default_is_the_default_model_by_the_one_generator(deck_host):
    """No committed header: the build generates it from models/default with training.snn.c_header."""
    from training.snn.c_header import c_header

    assert not (DECK_DIR / "app" / "default_weights.h").exists()
    header = (DECK_DIR / "build" / "generated" / "default_weights.h").read_text()
    blob = (DECK_DIR.parent / "models" / "default" / "weights.snnw").read_bytes()
    assert header == c_header(blob, "snn_default_blob", source="models/default/weights.snnw")


def test_bench_prints_one_json_object_within_the_host_goal():
    out = subprocess.run(
        ["make", "-s", "-C", str(DECK_DIR), "bench"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("host_instructions_per_step", "m7_instructions_per_step", "flash_bytes", "ram_bytes", "baud"):
        assert key in result
    assert result["baud"] == 460800 and result["reply_line_fraction_500hz"] == 0.26
    assert 20000 < result["host_instructions_per_step"] <= 50000  # goal: <= 50 000 x86-64 per 3-axis step
    assert 10000 < result["m7_instructions_per_step"] <= 30000  # goal: <= 30 000 Cortex-M7 per 3-axis step
    assert result["host_instructions_per_step_mt19937"] > result["host_instructions_per_step"]
