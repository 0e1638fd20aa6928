"""The stratified generator ctrhash32s (rng_kind 2): its definition, its variance, and the deck's C++ core
bit for bit against the Python reference on a default-size network."""

from __future__ import annotations

import subprocess
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from training.snn.blob import read_blob, write_blob
from training.snn.params import RngKind
from training.snn.reference import ReferenceNetwork
from training.snn.rng import ctrhash_uniforms, hash32, stratified_uniforms, stratum_offsets

REPO = Path(__file__).resolve().parents[2]
DECK = REPO / "deck_firmware"
DEFAULT_BLOB = REPO / "models" / "default" / "weights.snnw"


def test_stratum_offsets_are_the_golden_weyl_sequence():
    offsets = stratum_offsets(5)
    phi = (5**0.5 - 1) / 2
    assert offsets.dtype == np.float32
    assert offsets.tolist() == [np.float32(k * phi - np.floor(k * phi)) for k in range(5)]
    assert offsets[0] == 0.0 and abs(float(offsets[1]) - 0.618034) < 1e-6


def test_one_draw_per_pathway_shared_by_both_units_of_a_pair():
    units = (4, 6)
    u = stratified_uniforms(7, np.array([3]), units)[0]
    base = ctrhash_uniforms(7, 3, 2)
    # A scalar h for the first draw, independent of the vectorised one.
    word = int(hash32(hash32(np.array([3 ^ 7], dtype=np.uint32)))[0])
    assert base[0] == np.float32((word >> 8) * 2.0**-24)
    assert u[0] == u[1] == base[0]
    for pair in range(3):
        want = np.float32(base[1] + stratum_offsets(3)[pair])
        want = np.float32(want - np.float32(1.0)) if want >= 1.0 else want
        assert u[4 + 2 * pair] == u[5 + 2 * pair] == want
    assert np.all((u >= 0.0) & (u < 1.0))


def test_a_polarity_count_stays_within_two_of_its_mean_while_each_unit_is_bernoulli():
    steps = np.arange(4000)
    u = stratified_uniforms(1, steps, (80,))[:, 0::2]  # [T, 40] one uniform per pair
    p = 0.37
    counts = (u < p).sum(axis=1)
    assert abs(counts.mean() - 40 * p) < 0.1
    assert np.abs(counts - 40 * p).max() <= 2.0  # independent draws: std 3.05, so max ~ 11
    # Each unit on its own is still a Bernoulli(p) encoder.
    assert abs((u[:, 17] < p).mean() - p) < 0.03


def _kind2_blob(tmp_path: Path) -> Path:
    params = replace(read_blob(DEFAULT_BLOB.read_bytes()), rng_kind=RngKind.CTRHASH32S, rng_seed=99)
    data = write_blob(params)
    assert data[12] == 2 and zlib.crc32(data[:-4]) == int.from_bytes(data[-4:], "little")
    path = tmp_path / "kind2.snnw"
    path.write_bytes(data)
    return path


def test_the_deck_core_matches_the_reference_with_stratified_draws(tmp_path):
    subprocess.run(["make", "-s", "-C", str(DECK), "host"], check=True, capture_output=True, timeout=300)
    blob = _kind2_blob(tmp_path)
    rng = np.random.default_rng(5)
    n = 1500
    setpoint = np.cumsum(rng.normal(0, 8, (n, 3)), axis=0).astype(np.float32)
    measured = (setpoint + rng.normal(0, 40, (n, 3))).astype(np.float32)
    reset = np.zeros(n, dtype=int)
    reset[700:720] = 1
    lines = [
        f"{r} " + " ".join(f"{v:.9g}" for v in (*sp, *m))
        for r, sp, m in zip(reset, setpoint, measured, strict=True)
    ]
    inp = tmp_path / "in.txt"
    inp.write_text("\n".join(lines) + "\n")
    out = subprocess.run(
        [str(DECK / "build" / "host" / "deck_replay"), str(blob), str(inp)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    rows = [line.split() for line in out.stdout.splitlines()]
    got = np.array([[float(v) for v in row[:9]] for row in rows], dtype=np.float32)
    net = ReferenceNetwork(read_blob(blob.read_bytes()))
    trace = net.run(setpoint, measured, reset == 0)
    assert net.draws_per_step == 9
    assert got.shape == (n, 9)
    assert np.array_equal(got.view(np.uint32), trace.terms.reshape(n, 9).view(np.uint32))


@pytest.mark.parametrize("kind", [RngKind.CTRHASH32, RngKind.CTRHASH32S])
def test_the_blob_round_trips_the_generator_kind(kind):
    params = replace(read_blob(DEFAULT_BLOB.read_bytes()), rng_kind=kind)
    assert read_blob(write_blob(params)).rng_kind == kind
