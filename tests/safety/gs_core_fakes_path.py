"""The virtual-time stand-in Crazyflie of tests/gs_core, for the property tests here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "safety_gs_core_fakes", Path(__file__).resolve().parents[1] / "gs_core" / "gs_core_fakes.py"
)
_module = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_module)
FakeCrazyflie = _module.FakeCrazyflie
