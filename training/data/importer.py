"""usdlog -> dataset, losslessly: the same float32 bits, the µs timestamps, the source's sha256.

The synchronous ``fixedFrequency`` event becomes the dataset's rows; the timestamp column is the firmware's
u64 µs stamp as int64 and every variable keeps its logged dtype. The nominal rate is estimated from the
median sample spacing (the µSD config's frequency is not stored in the file).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.files import read_input_bytes
from training.data.dataset import TIME_CHANNEL, Dataset, dataset_in_memory, open_dataset, write_dataset
from training.data.usdlog import FIXED_FREQUENCY_NAME, MAX_USDLOG_BYTES, UsdLog, decode_usdlog

# struct code -> dataset dtype name
_DTYPE_NAMES = {
    "B": "uint8",
    "b": "int8",
    "H": "uint16",
    "h": "int16",
    "I": "uint32",
    "i": "int32",
    "f": "float32",
    "e": "float16",
    "Q": "uint64",
    "q": "int64",
    "d": "float64",
}


def unit_of(name: str) -> str:
    """Units of the variables this project logs (firmware names)."""
    if name == TIME_CHANNEL:
        return "us"
    if name.startswith("gyro.") or (name.startswith("controller.") and name.endswith("Rate")):
        return "deg/s"
    if name.startswith(("pid_rate.", "snn_pid.")):
        return "cmd"  # rate-PID command units (the int16 actuator scale before saturation)
    if name.startswith("acc."):
        return "g"
    return ""


def nominal_rate_hz(timestamp_us: np.ndarray) -> float:
    """1 / median spacing, to 0.1 Hz (the median ignores the start-up gaps of the logs)."""
    if len(timestamp_us) < 2:
        return 0.0
    median = float(np.median(np.diff(timestamp_us.astype(np.int64))))
    return round(1e6 / median, 1) if median > 0 else 0.0


def _event_for_import(log: UsdLog) -> str:
    if FIXED_FREQUENCY_NAME in log.events:
        return FIXED_FREQUENCY_NAME
    if len(log.events) == 1:
        return next(iter(log.events))
    raise UserFacingError(f"{log.path}: no fixedFrequency event and several event types {sorted(log.events)}")


def usdlog_manifest_and_columns(log: UsdLog, source_sha256: str, source_bytes: int):
    """The manifest fields and columns of a usdlog's import (shared by the on-disk and in-memory paths)."""
    event_name = _event_for_import(log)
    columns = log.events[event_name]
    event = next(t for t in log.event_types if t.name == event_name)
    channels = [{"name": TIME_CHANNEL, "dtype": "int64", "unit": "us"}]
    channels += [
        {"name": v.name, "dtype": _DTYPE_NAMES[v.type_code], "unit": unit_of(v.name)} for v in event.variables
    ]
    skipped = sorted(set(log.events) - {event_name})
    notes = list(log.warnings)
    if skipped:
        notes.append(f"event types not imported: {skipped}")
    name = f"{log.path.parent.name}/{log.path.name}" if log.path.parent.name else log.path.name
    fields = {
        "name": name,
        "source_kind": "usd",
        "source_files": [
            {
                "name": log.path.name,
                "sha256": source_sha256,
                "bytes": source_bytes,
                "usdlog_version": log.version,
                "event": event_name,
                "crc_ok": log.crc_ok,
            }
        ],
        "channels": channels,
        "rate_hz": nominal_rate_hz(columns[TIME_CHANNEL]),
        "synchronous": event_name == FIXED_FREQUENCY_NAME,
        "notes": "; ".join(notes),
    }
    return fields, columns


def _read(usd_path: Path, strict: bool) -> tuple[UsdLog, bytes]:
    data = read_input_bytes(usd_path, "a µSD log", MAX_USDLOG_BYTES)
    return decode_usdlog(data, usd_path, strict=strict), data


def _check_rate(fields: dict, usd_path: Path) -> None:
    if fields["rate_hz"] <= 0:
        raise UserFacingError(
            f"{usd_path}: fewer than two records with increasing timestamps; nothing to import"
        )


def import_usdlog(usd_path: str | Path, out_dir: str | Path, strict: bool = True) -> Dataset:
    """Write the dataset directory ``out_dir`` from a usdlog (0.5 s chunks: 250 rows at 500 Hz), atomically:
    the directory appears complete or not at all."""
    usd_path = Path(usd_path)
    log, data = _read(usd_path, strict)
    fields, columns = usdlog_manifest_and_columns(log, hashlib.sha256(data).hexdigest(), len(data))
    _check_rate(fields, usd_path)
    write_dataset(out_dir, fields, columns)
    return open_dataset(out_dir)


def usdlog_dataset(usd_path: str | Path, strict: bool = True) -> Dataset:
    """The same import, kept in memory."""
    usd_path = Path(usd_path)
    log, data = _read(usd_path, strict)
    fields, columns = usdlog_manifest_and_columns(log, hashlib.sha256(data).hexdigest(), len(data))
    _check_rate(fields, usd_path)
    return dataset_in_memory(fields, columns, str(usd_path))
