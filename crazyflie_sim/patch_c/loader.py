"""Load one of the firmware patch's pure-C libraries (``cf_firmware_patch/build/lib*.so``) for the simulator.

The simulator runs the patch's own C (``snn_link``, ``snn_failsafe``) rather than a Python copy of it. A
wrapper mirrors the C state struct with ctypes; the library exports ``<prefix>_sizeof()`` so that a struct
changed on one side only is caught at load time instead of corrupting memory."""

from __future__ import annotations

import ctypes
from pathlib import Path


def load_checked_library(
    path: Path, state: type[ctypes.Structure], sizeof_symbol: str, error: type[Exception], wrapper: str
) -> ctypes.CDLL:
    """``ctypes.CDLL(path)`` after checking it exists and that ``sizeof_symbol()`` equals the size of
    ``state``; raises ``error`` naming the build command or the two files to update together."""
    if not path.is_file():
        raise error(f"{path} not found: build it with `make -C cf_firmware_patch host`")
    lib = ctypes.CDLL(str(path))
    sizeof = getattr(lib, sizeof_symbol)
    sizeof.restype = ctypes.c_uint32
    if sizeof() != ctypes.sizeof(state):
        raise error(
            f"{path}: {state.__name__.lstrip('_')} is {sizeof()} bytes in C but {ctypes.sizeof(state)} in "
            f"{wrapper}; rebuild the library and update {wrapper} together"
        )
    return lib
