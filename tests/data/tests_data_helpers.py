"""Small fixtures shared by the data tests (a plain module: tests/data is on sys.path under pytest)."""

from __future__ import annotations

import numpy as np

CHANNELS = [
    ("timestamp_us", "int64", "us"),
    ("gyro.x", "float32", "deg/s"),
    ("gyro.y", "float32", "deg/s"),
    ("gyro.z", "float32", "deg/s"),
    ("controller.rollRate", "float32", "deg/s"),
    ("controller.pitchRate", "float32", "deg/s"),
    ("controller.yawRate", "float32", "deg/s"),
]
ROW_BYTES = 8 + 6 * 4


def make_fields(**overrides) -> dict:
    fields = {
        "source_kind": "appchannel",
        "channels": list(CHANNELS),
        "rate_hz": 500.0,
        "synchronous": True,
    }
    fields.update(overrides)
    return fields


def rows(start: int, n: int, period_us: int = 2000) -> dict[str, np.ndarray]:
    """Rows ``start .. start + n - 1``: every value is a function of its index, so any slice is checkable."""
    index = np.arange(start, start + n)
    columns = {"timestamp_us": index.astype(np.int64) * period_us}
    for k, (name, _, _) in enumerate(CHANNELS[1:]):
        columns[name] = (np.sin(index * 0.01 + k) * 50).astype(np.float32)
    return columns
