"""What is installed and working, with a remedy for each missing piece.

``run_checks()`` returns a list of ``Check`` results; the CLI prints them and the TUI can show them. Each
check is cheap (no builds, no network) so the command answers in about a second.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import shutil
import subprocess
import sys
from dataclasses import asdict, dataclass

from neurocf_common.paths import SHARED_DATA

# (distribution name, import name, why the product needs it)
PYTHON_PACKAGES = (
    ("torch", "torch", "training and the reference inference"),
    ("cflib", "cflib", "the link to the Crazyflie and the simulator"),
    ("textual", "textual", "the TUI"),
    ("numpy", "numpy", "datasets and the bit-exact reference inference"),
    ("pyserial", "serial", "the deck's USB serial port"),
    ("PyYAML", "yaml", "log configurations and flight sequences"),
)

# (executable, Debian package, what it is for, the flag that prints its version or None)
SYSTEM_TOOLS = (
    ("g++", "g++", "the deck firmware's host build and deck_sim", "--version"),
    (
        "arm-none-eabi-g++",
        "gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib",
        "the Cortex-M7 build of the deck core",
        "--version",
    ),
    ("qemu-system-arm", "qemu-system-arm", "running the Cortex-M7 build (machine mps2-an500)", "--version"),
    ("teensy_loader_cli", "teensy-loader-cli", "flashing the deck's firmware onto a Teensy 4.0", None),
    ("valgrind", "valgrind", "instruction-count benchmarks", "--version"),
    ("socat", "socat", "pty pairs for serial tests", "-V"),
    ("tmux", "tmux", "the terminal smoke test of the TUI", "-V"),
)


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str
    remedy: str = ""


def _python_package(dist: str, module: str, purpose: str) -> Check:
    try:
        version = importlib.metadata.version(dist)
        importlib.import_module(module)
    except Exception as exc:  # any import failure is what doctor exists to report
        return Check(
            f"python:{dist}",
            False,
            f"not importable ({exc.__class__.__name__}): needed for {purpose}",
            "run `make setup` (or `bash scripts/setup.sh`)",
        )
    return Check(f"python:{dist}", True, f"{version}")


def _system_tool(exe: str, debian: str, purpose: str, version_flag: str | None = "--version") -> Check:
    path = shutil.which(exe)
    if path is None:
        return Check(f"tool:{exe}", False, f"not on PATH: needed for {purpose}", f"apt-get install {debian}")
    version = ""
    if version_flag:
        try:
            out = subprocess.run([exe, version_flag], capture_output=True, text=True, timeout=5)
            text = (out.stdout or out.stderr).strip()
            # socat prints a banner line first; the line naming the version is the useful one.
            lines = [ln for ln in text.splitlines() if "version" in ln.lower()] or text.splitlines()
            version = lines[0].strip() if lines else ""
        except (OSError, subprocess.TimeoutExpired):
            pass
    return Check(f"tool:{exe}", True, version or path)


def _shared_data() -> Check:
    path = SHARED_DATA
    if (path / "README.md").is_file():
        return Check("data:shared", True, str(path))
    return Check(
        "data:shared",
        False,
        f"{path} absent: real-flight tests skip, synthetic data still works",
        "optional: place the authors' flight data at ../shared/data",
    )


def run_checks() -> list[Check]:
    checks = [
        Check(
            "python",
            sys.version_info >= (3, 11),
            sys.version.split()[0],
            "" if sys.version_info >= (3, 11) else "install Python 3.11 or newer",
        )
    ]
    checks += [_python_package(*spec) for spec in PYTHON_PACKAGES]
    checks += [_system_tool(*spec) for spec in SYSTEM_TOOLS]
    checks.append(_shared_data())
    return checks


def as_dicts(checks: list[Check]) -> list[dict]:
    return [asdict(check) for check in checks]
