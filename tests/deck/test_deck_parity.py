"""Parity of the C++ core with the Python reference (``training.snn.reference``): same weights, seed and
inputs give identical spike trains and bit-equal outputs, over real logged flights quantised exactly as
the wire carries them (int16, 0.1 deg/s; terms saturated to int16), on the host build and on the
Cortex-M7 build under QEMU. Includes disarmed stretches (reset, then a zero-input step) and a crash."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from deck_test_helpers import DECK_DIR, run_replay

from neurocf_common.protocols import uart
from training.replay import load_replay_inputs
from training.snn.blob import read_blob
from training.snn.reference import run

pytestmark = pytest.mark.shared_data


def wire_flight(shared_data, log: str):
    """A real flight's rates as the Crazyflie puts them on the wire, and an armed mask with disarmed
    stretches (the first 300 steps and 200 steps in the middle)."""
    inputs = load_replay_inputs(shared_data / "crazyflie-suite" / log)
    sp_wire = uart.rate_to_wire(inputs.setpoint)
    m_wire = uart.rate_to_wire(inputs.measured)
    armed = np.ones(len(sp_wire), bool)
    armed[:300] = False
    armed[len(armed) // 2 : len(armed) // 2 + 200] = False
    return sp_wire, m_wire, armed


def wire_lines(sp_wire, m_wire, armed) -> list[str]:
    return [
        f"{int(not a)} " + " ".join(str(int(v)) for v in (*sp, *m))
        for sp, m, a in zip(sp_wire, m_wire, armed, strict=True)
    ]


def reference_wire(blob: bytes, sp_wire, m_wire, armed, keep_spikes=False):
    trace = run(
        read_blob(blob), uart.rate_from_wire(sp_wire), uart.rate_from_wire(m_wire), armed, keep_spikes
    )
    return trace, uart.sat_i16(trace.terms.reshape(len(armed), 9))


@pytest.mark.parametrize("log", ["snn_flown/log07", "pid_flown/log00"])
@pytest.mark.parametrize("which", ["authors", "test"])
def test_host_core_matches_reference_on_wire_inputs(
    deck_host, authors_blob_path, test_blob_path, shared_data, tmp_path, log, which
):
    blob_path = authors_blob_path if which == "authors" else test_blob_path
    sp_wire, m_wire, armed = wire_flight(shared_data, log)
    assert len(armed) >= 10000
    trace, want = reference_wire(blob_path.read_bytes(), sp_wire, m_wire, armed)
    out = run_replay(
        deck_host / "deck_replay", blob_path, wire_lines(sp_wire, m_wire, armed), tmp_path, "--wire"
    )
    got = np.array([[int(v) for v in f[:9]] for f in out], np.int16)
    spikes = np.array([[int(v) for v in f[9:18]] for f in out])
    assert np.array_equal(got, want), f"{np.count_nonzero(got != want)} wire terms differ"
    assert np.array_equal(spikes, trace.hid_count.reshape(len(armed), 9))
    assert np.count_nonzero(want) > len(armed)  # the network is alive, not trivially zero


@pytest.mark.parametrize("axis", [0, 1])
def test_spike_trains_identical(deck_host, authors_blob_path, shared_data, tmp_path, axis):
    sp_wire, m_wire, armed = wire_flight(shared_data, "snn_flown/log07")
    n = 4000
    sp_wire, m_wire, armed = sp_wire[:n], m_wire[:n], armed[:n]
    trace, _ = reference_wire(authors_blob_path.read_bytes(), sp_wire, m_wire, armed, keep_spikes=True)
    out = run_replay(
        deck_host / "deck_replay", authors_blob_path, wire_lines(sp_wire, m_wire, armed), tmp_path,
        "--wire", "--internal", str(axis),
    )  # fmt: skip
    for k in range(3):
        for col, which in ((18 + 3 * k, "enc"), (19 + 3 * k, "hid")):
            cpp = np.array([[c == "1" for c in f[col]] for f in out])
            ref = trace.spikes(which, axis, k)
            assert np.array_equal(cpp, ref), f"axis {axis} pathway {'PID'[k]} {which} trains differ"


def test_m7_build_under_qemu_matches_host(
    deck_host, test_blob_path, authors_blob_path, shared_data, tmp_path
):
    """The Cortex-M7 build (deck_replay cross-compiled, run under qemu-system-arm -M mps2-an500 with
    semihosting) prints exactly the host build's output over a whole real flight, for both networks."""
    subprocess.run(["make", "-s", "-C", str(DECK_DIR), "m7"], check=True, capture_output=True)
    sp_wire, m_wire, armed = wire_flight(shared_data, "snn_flown/log07")
    inp = tmp_path / "wire.txt"
    inp.write_text("\n".join(wire_lines(sp_wire, m_wire, armed)) + "\n")
    for blob in (authors_blob_path, test_blob_path):
        host = subprocess.run(
            [str(deck_host / "deck_replay"), "--wire", str(blob), str(inp)], capture_output=True, check=True
        ).stdout
        m7 = subprocess.run(
            [
                "qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
                "-semihosting-config",
                f"enable=on,target=native,arg=deck_replay,arg=--wire,arg={blob},arg={inp}",
                "-kernel", str(DECK_DIR / "build" / "m7" / "m7_replay.elf"),
            ],
            capture_output=True, check=True, timeout=240,
        ).stdout  # fmt: skip
        assert m7.count(b"\n") == len(armed) >= 10000
        assert m7 == host
