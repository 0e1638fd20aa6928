"""Parity of the deck's C++ core with the Python reference on a flight log.

Both run the same blob on the same inputs, quantised exactly as the UART carries them: each rate is
``w = sat_i16(rint(f32(v) · 10))`` (0.1 deg/s) and the deck works on ``f32(w) / 10``; the measured
pitch is the rate loop's, −gyro.y. The C++ side is ``deck_replay --wire`` of the host build (it converts
the int16 inputs as the deck converts a request and prints the nine int16 terms a reply carries and the
nine hidden spike counts); the Python side is ``training.snn.reference`` on ``f32(w) / 10`` with the terms
saturated to int16 as the reply does. Every step is armed (a flight log carries no thrust); the network
starts from its reset state, as after a disarmed frame.

Reported: steps compared, steps where any hidden spike count differs, steps where any reply term
differs, the first differing step and the largest |term difference| in reply units (rate-PID command
units, int16)."""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DECK_REPLAY
from neurocf_common.protocols import uart
from training.snn.params import NetworkParams
from training.snn.reference import ReferenceNetwork

DEFAULT_STEPS = 10_000


@dataclass(frozen=True)
class ParityResult:
    steps: int
    spike_mismatch_steps: int
    max_abs_output_diff: int
    output_mismatch_steps: int
    first_mismatch_step: int | None

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class WireInputs:
    setpoint: np.ndarray  # [T, 3] int16, 0.1 deg/s
    measured: np.ndarray  # [T, 3] int16, 0.1 deg/s, pitch = -gyro.y


def wire_inputs(setpoint_dps: np.ndarray, measured_dps: np.ndarray) -> WireInputs:
    return WireInputs(uart.rate_to_wire(setpoint_dps), uart.rate_to_wire(measured_dps))


def log_wire_inputs(log: Path, steps: int) -> WireInputs:
    """The first ``steps`` rows of a usdlog (or dataset) as the wire would carry them."""
    from training.replay import load_replay_inputs

    inputs = load_replay_inputs(log)
    if len(inputs.setpoint) == 0:
        raise UserFacingError(f"{log}: the log has no samples")
    return wire_inputs(inputs.setpoint[:steps], inputs.measured[:steps])


def reference_outputs(params: NetworkParams, inputs: WireInputs) -> tuple[np.ndarray, np.ndarray]:
    """(terms [T, 9] int16 as the reply carries them, hidden spike counts [T, 9])."""
    trace = ReferenceNetwork(params).run(
        uart.rate_from_wire(inputs.setpoint), uart.rate_from_wire(inputs.measured)
    )
    n = len(inputs.setpoint)
    return uart.sat_i16(trace.terms.reshape(n, 9)), trace.hid_count.reshape(n, 9).astype(np.int64)


def core_outputs(
    blob: bytes, inputs: WireInputs, binary: Path = DECK_REPLAY
) -> tuple[np.ndarray, np.ndarray]:
    """The same two arrays from the C++ core (``deck_replay --wire``)."""
    if not binary.is_file():
        raise UserFacingError(f"{binary} is missing: build it with `make -C deck_firmware host`")
    n = len(inputs.setpoint)
    rows = np.concatenate([np.zeros((n, 1), np.int64), inputs.setpoint, inputs.measured], axis=1)
    with tempfile.TemporaryDirectory(prefix="deck-parity-") as tmp:
        blob_path, input_path = Path(tmp) / "weights.snnw", Path(tmp) / "wire.txt"
        blob_path.write_bytes(blob)
        np.savetxt(input_path, rows, fmt="%d")
        done = subprocess.run(
            [str(binary), "--wire", str(blob_path), str(input_path)], capture_output=True, text=True
        )
    if done.returncode != 0:
        raise UserFacingError(
            f"the deck core refused the run: {done.stderr.strip() or f'exit {done.returncode}'}"
        )
    out = np.array([line.split()[:18] for line in done.stdout.splitlines()], dtype=np.int64).reshape(-1, 18)
    if len(out) != n:
        raise UserFacingError(f"deck_replay printed {len(out)} steps for {n} inputs")
    return out[:, :9].astype(np.int16), out[:, 9:18]


def compare(
    ref_terms: np.ndarray, ref_spikes: np.ndarray, core_terms: np.ndarray, core_spikes: np.ndarray
) -> ParityResult:
    spike_bad = np.any(ref_spikes != core_spikes, axis=1)
    diff = np.abs(ref_terms.astype(np.int64) - core_terms.astype(np.int64))
    term_bad = np.any(diff != 0, axis=1)
    bad = np.flatnonzero(spike_bad | term_bad)
    return ParityResult(
        steps=len(ref_terms),
        spike_mismatch_steps=int(spike_bad.sum()),
        max_abs_output_diff=int(diff.max()) if diff.size else 0,
        output_mismatch_steps=int(term_bad.sum()),
        first_mismatch_step=int(bad[0]) if len(bad) else None,
    )


def parity(
    params: NetworkParams, blob: bytes, inputs: WireInputs, binary: Path = DECK_REPLAY
) -> ParityResult:
    return compare(*reference_outputs(params, inputs), *core_outputs(blob, inputs, binary))
