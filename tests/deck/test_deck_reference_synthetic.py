"""Parity with the Python reference without the authors' data: the 3-axis ctrhash32 default on a
synthetic wire input that saturates the encoders for 1200 steps (every IWTA counter reaches its clamp),
with disarmed stretches; and the Cortex-M7 build on the same input under QEMU."""

from __future__ import annotations

import importlib.util
import subprocess

import numpy as np
from deck_test_helpers import DECK_DIR, run_replay

from neurocf_common.protocols import uart
from training.snn.blob import read_blob
from training.snn.reference import ReferenceNetwork


def synthetic(steps: int) -> list[str]:
    spec = importlib.util.spec_from_file_location("m7_parity", DECK_DIR / "scripts" / "m7_parity.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.synthetic_lines(steps)


def test_host_matches_reference_through_the_counter_clamp(deck_host, test_blob_path, tmp_path):
    lines = synthetic(3000)
    arr = np.array([[int(v) for v in line.split()] for line in lines])
    net = ReferenceNetwork(read_blob(test_blob_path.read_bytes()))
    armed = arr[:, 0] == 0
    trace = net.run(uart.rate_from_wire(arr[:, 1:4]), uart.rate_from_wire(arr[:, 4:7]), armed)
    want = uart.sat_i16(trace.terms.reshape(-1, 9))
    out = run_replay(deck_host / "deck_replay", test_blob_path, lines, tmp_path, "--wire")
    got = np.array([[int(v) for v in f[:9]] for f in out])
    assert np.array_equal(got, want)
    assert np.array_equal(np.array([[int(v) for v in f[9:18]] for f in out]), trace.hid_count.reshape(-1, 9))
    # The clamp was reached: at step 2300 every IWTA counter sits at its bound.
    at_2300 = net.run(
        uart.rate_from_wire(arr[:2300, 1:4]), uart.rate_from_wire(arr[:2300, 4:7]), armed[:2300]
    )
    bound = net.layout.counter_bound
    iwta = bound > 0
    assert iwta.sum() == 240
    assert np.all(np.abs(at_2300.final_state.t[iwta]) == bound[iwta])


def test_qemu_m7_matches_host_on_synthetic_input():
    out = subprocess.run(
        ["make", "-s", "-C", str(DECK_DIR), "qemu-test"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "identical over 3000 steps" in out.stdout
