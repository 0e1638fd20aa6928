"""The firmware patch is a well-formed diff, up to date with its sources, touching only what it means to.

Set CF_FIRMWARE_DIR to a clean crazyflie-firmware 2026.08 checkout to also run `git apply --check`.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PATCH = REPO / "cf_firmware_patch" / "crazyflie-firmware-2026.08.patch"

EXPECTED_MODIFIED = {
    "src/modules/src/controller/controller_pid.c",
    "src/deck/drivers/src/Kconfig",
    "src/deck/drivers/src/Kbuild",
    "src/deck/backends/Kconfig",
    "src/deck/drivers/src/usddeck.c",
}
# new file in the firmware -> its one source in this repository
EXPECTED_NEW = {
    "src/deck/drivers/src/cf_deck_uart.h": "deck_firmware/protocol/cf_deck_uart.h",
    "src/deck/drivers/src/snn_link.h": "cf_firmware_patch/src/snn_link.h",
    "src/deck/drivers/src/snn_link.c": "cf_firmware_patch/src/snn_link.c",
    "src/deck/drivers/src/snn_failsafe.h": "cf_firmware_patch/src/snn_failsafe.h",
    "src/deck/drivers/src/snn_failsafe.c": "cf_firmware_patch/src/snn_failsafe.c",
    "src/deck/drivers/src/snn_stream.h": "cf_firmware_patch/src/snn_stream.h",
    "src/deck/drivers/src/snn_teensy_deck.c": "cf_firmware_patch/src/snn_teensy_deck.c",
    "src/deck/drivers/interface/snn_rate_hook.h": "cf_firmware_patch/src/snn_rate_hook.h",
    "configs/snn_teensy_defconfig": "cf_firmware_patch/src/snn_teensy_defconfig",
}


class PatchFormatError(ValueError):
    pass


@dataclass
class FileDiff:
    path: str
    new_file: bool
    added: list[str] = field(default_factory=list)  # '+' lines without the prefix, with their newline
    context_and_removed: list[str] = field(default_factory=list)


HUNK = re.compile(r"^@@ -(\d+)(?:,(\d+))? \+(\d+)(?:,(\d+))? @@")


def parse_patch(text: str) -> list[FileDiff]:
    """Strict unified-diff reader: every hunk's line counts must match its header."""
    lines = text.splitlines(keepends=True)
    files: list[FileDiff] = []
    i = 0
    while i < len(lines) and not lines[i].startswith("diff --git "):
        i += 1  # free text before the first diff (git apply ignores it)
    while i < len(lines):
        m = re.match(r"^diff --git a/(\S+) b/(\S+)\n$", lines[i])
        if not m or m.group(1) != m.group(2):
            raise PatchFormatError(f"line {i + 1}: expected 'diff --git a/P b/P', got {lines[i]!r}")
        path = m.group(1)
        i += 1
        new_file = False
        if i < len(lines) and lines[i].startswith("new file mode "):
            new_file = True
            i += 1
        if i + 1 >= len(lines):
            raise PatchFormatError(f"{path}: truncated file header")
        want_old = "--- /dev/null\n" if new_file else f"--- a/{path}\n"
        if lines[i] != want_old or lines[i + 1] != f"+++ b/{path}\n":
            raise PatchFormatError(f"{path}: bad ---/+++ header {lines[i]!r} {lines[i + 1]!r}")
        i += 2
        diff = FileDiff(path, new_file)
        hunks = 0
        while i < len(lines) and not lines[i].startswith("diff --git "):
            h = HUNK.match(lines[i])
            if not h:
                raise PatchFormatError(f"{path}: line {i + 1}: expected a hunk header, got {lines[i]!r}")
            old_n = int(h.group(2)) if h.group(2) is not None else 1
            new_n = int(h.group(4)) if h.group(4) is not None else 1
            if new_file and (h.group(1) != "0" or old_n != 0):
                raise PatchFormatError(f"{path}: a new file's hunk must start at -0,0")
            i += 1
            hunks += 1
            while old_n > 0 or new_n > 0:
                if i >= len(lines):
                    raise PatchFormatError(
                        f"{path}: hunk ends early ({old_n} old, {new_n} new lines missing)"
                    )
                line = lines[i]
                tag, body = line[:1], line[1:]
                if tag == " ":
                    old_n -= 1
                    new_n -= 1
                    diff.context_and_removed.append(body)
                elif tag == "-":
                    old_n -= 1
                    diff.context_and_removed.append(body)
                elif tag == "+":
                    new_n -= 1
                    diff.added.append(body)
                elif line.startswith("\\ No newline"):
                    pass
                else:
                    raise PatchFormatError(f"{path}: line {i + 1}: bad hunk line {line!r}")
                if old_n < 0 or new_n < 0:
                    raise PatchFormatError(f"{path}: hunk longer than its header says (line {i + 1})")
                i += 1
        if hunks == 0:
            raise PatchFormatError(f"{path}: no hunks")
        files.append(diff)
    if not files:
        raise PatchFormatError("no diffs in the patch")
    return files


@pytest.fixture(scope="module")
def patch_text() -> str:
    return PATCH.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def diffs(patch_text: str) -> dict[str, FileDiff]:
    return {d.path: d for d in parse_patch(patch_text)}


def test_patch_is_generated_from_current_sources() -> None:
    result = subprocess.run(
        [sys.executable, str(REPO / "cf_firmware_patch/gen/make_patch.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr


def test_patch_touches_exactly_the_intended_files(diffs: dict[str, FileDiff]) -> None:
    modified = {p for p, d in diffs.items() if not d.new_file}
    created = {p for p, d in diffs.items() if d.new_file}
    assert modified == EXPECTED_MODIFIED
    assert created == set(EXPECTED_NEW)


def test_new_files_are_their_sources_byte_for_byte(diffs: dict[str, FileDiff]) -> None:
    for target, source in EXPECTED_NEW.items():
        carried = "".join(diffs[target].added).encode("utf-8")
        assert carried == (REPO / source).read_bytes(), f"{target} differs from {source}"


def test_changes_to_existing_files_stay_small(diffs: dict[str, FileDiff]) -> None:
    added = {p: len(diffs[p].added) for p in EXPECTED_MODIFIED}
    assert added["src/modules/src/controller/controller_pid.c"] <= 15, added
    assert added["src/deck/drivers/src/usddeck.c"] <= 3, added
    assert sum(added.values()) < 70, added


def test_controller_hook_is_compiled_in_and_sees_the_pids_inputs(
    diffs: dict[str, FileDiff], patch_text: str
) -> None:
    added = "".join(diffs["src/modules/src/controller/controller_pid.c"].added)
    # The firmware does not force-include autoconf.h: without it the #ifdef silently drops the hook.
    assert added.index('#include "autoconf.h"') < added.index("#ifdef CONFIG_DECK_SNN_TEENSY")
    call = added[added.index("snnRateHookApply(") :]
    call = call[: call.index(";")]
    assert "sensors->gyro.x, -sensors->gyro.y, sensors->gyro.z" in call
    assert "rateDesired.roll, rateDesired.pitch, rateDesired.yaw" in call
    # Placed after the stock rate PID's output is read (the context line closing the
    # attitudeControllerGetActuatorOutput call) and before the controller negates yaw.
    hunk = patch_text[patch_text.index("+++ b/src/modules/src/controller/controller_pid.c") :]
    hunk = hunk[: hunk.index("\ndiff --git")]
    assert re.search(
        r"\n {41}&control->yaw\);\n \n\+#ifdef CONFIG_DECK_SNN_TEENSY\n"
        r"(\+.*\n)+ {5}control->yaw = -control->yaw;\n",
        hunk,
    ), hunk


def test_deck_is_forced_on_and_uart_selectable(diffs: dict[str, FileDiff]) -> None:
    backends = "".join(diffs["src/deck/backends/Kconfig"].added)
    assert 'default "bcTeensy" if DECK_SNN_TEENSY' in backends
    kconfig = "".join(diffs["src/deck/drivers/src/Kconfig"].added)
    for symbol in (
        "DECK_SNN_TEENSY",
        "DECK_SNN_TEENSY_UART1",
        "DECK_SNN_TEENSY_UART2",
        "DECK_SNN_TEENSY_BAUDRATE",
    ):
        assert f"config {symbol}\n" in kconfig
    assert "default 460800" in kconfig
    driver = (REPO / "cf_firmware_patch/src/snn_teensy_deck.c").read_text()
    assert '.name = "bcTeensy"' in driver


def test_usd_limit_is_raised_for_the_training_config(diffs: dict[str, FileDiff]) -> None:
    added = "".join(diffs["src/deck/drivers/src/usddeck.c"].added)
    m = re.search(r"#define MAX_USD_LOG_VARIABLES_PER_EVENT\s+\((\d+)\)", added)
    assert m and int(m.group(1)) >= 26


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda t: t.replace("@@ -0,0 +1,", "@@ -0,0 +1,9", 1),  # count larger than the hunk
        lambda t: re.sub(r"@@ -(\d+),(\d+) \+(\d+),(\d+) @@", r"@@ -\1,\2 +\3,1 @@", t, count=1),  # shorter
        lambda t: t.replace("\n+", "\n*", 1),  # a line with no diff prefix
        lambda t: t.replace("+++ b/", "+++ c/", 1),  # mismatched file header
        lambda t: t[: len(t) // 2],  # truncated patch
    ],
)
def test_malformed_patches_are_rejected(patch_text: str, corrupt) -> None:
    with pytest.raises(PatchFormatError):
        parse_patch(corrupt(patch_text))


def test_git_apply_check_on_a_firmware_checkout() -> None:
    checkout = os.environ.get("CF_FIRMWARE_DIR")
    if not checkout:
        pytest.skip(
            "set CF_FIRMWARE_DIR to a clean crazyflie-firmware 2026.08 checkout to run git apply --check"
        )
    result = subprocess.run(
        ["git", "-C", checkout, "apply", "--check", str(PATCH)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


def test_every_new_c_file_is_compiled(diffs: dict[str, FileDiff]) -> None:
    kbuild = "".join(diffs["src/deck/drivers/src/Kbuild"].added)
    for target in EXPECTED_NEW:
        if target.endswith(".c"):
            assert f"obj-$(CONFIG_DECK_SNN_TEENSY)          += {Path(target).stem}.o\n" in kbuild, target
