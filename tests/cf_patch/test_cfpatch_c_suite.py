"""The C test suites of the firmware patch (make -C cf_firmware_patch test): the state machine under
fault injection, the link-loss failsafe rule, and the driver itself on stand-ins of the firmware
interfaces (UART1 and UART2 builds)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path


def test_c_suites_pass_and_pin_the_4ms_fallback_bound(patch_dir: Path) -> None:
    result = subprocess.run(["make", "-C", str(patch_dir), "test"], capture_output=True, text=True)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    summaries = re.findall(r"(test_\w+): (\d+) checks, (\d+) failures", out)
    assert [name for name, _, _ in summaries] == [
        "test_snn_link",
        "test_snn_failsafe",
        "test_deck_driver",
        "test_deck_driver",
    ], out
    for name, checks, fails in summaries:
        assert int(fails) == 0 and int(checks) > 100, f"{name}: {checks} checks, {fails} failures"
    worst = re.search(r"worst fallback delay .*: (\d+) us \(bound 4000\)", out)
    assert worst is not None, out
    assert 0 < int(worst.group(1)) <= 4000
