"""The two uniform generators against published and hand-computed vectors (docs/network.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from training.snn.rng import (
    CtrHashState,
    Mt19937State,
    Mt19937Stream,
    ctrhash_raw,
    ctrhash_uniforms,
    draw_block,
    hash32,
)

VECTORS = Path(__file__).parent / "vectors"
MASK = 0xFFFFFFFF


def scalar_hash(x: int) -> int:
    """``h`` written out on Python ints, one stage per line, independent of the numpy version."""
    x &= MASK
    x ^= x >> 16
    x = (x * 0x7FEB352D) & MASK
    x ^= x >> 15
    x = (x * 0x846CA68B) & MASK
    return x ^ (x >> 16)


def scalar_ctrhash(seed: int, step: int, k: int) -> int:
    return scalar_hash((scalar_hash(step ^ seed) + k * 0x9E3779B9) & MASK)


def test_mt19937_matches_the_golden_table():
    table = json.loads((VECTORS / "mt19937.json").read_text())
    stream = Mt19937Stream(table["seed"])
    raw = stream.raw(641)
    uniforms = Mt19937Stream(table["seed"]).uniforms(641)
    for draw, u, expected in table["vectors"]:
        assert int(raw[draw]) == u
        assert float(uniforms[draw]) == expected
    assert uniforms.dtype == np.float32


def test_mt19937_seed_keeps_only_the_low_32_bits():
    assert Mt19937Stream(12423534895).raw(3).tolist() == Mt19937Stream(3833600303).raw(3).tolist()


def test_mt19937_uniform_can_round_up_to_one():
    from training.snn.rng import mt_uniforms_from_raw

    raw = np.array([2**32 - 1, 2**32 - 128, 2**32 - 129, 0], dtype=np.uint32)
    assert mt_uniforms_from_raw(raw).tolist() == [1.0, 1.0, float(np.float32((2**32 - 129) / 2**32)), 0.0]


def test_mt19937_state_is_explicit_and_resumable():
    whole = Mt19937Stream(7).uniforms(2000)
    first = Mt19937Stream(7)
    head = first.uniforms(700)
    saved = Mt19937State.from_json(json.loads(json.dumps(first.state.to_json())))
    tail = Mt19937Stream(state=saved).uniforms(1300)
    assert np.array_equal(np.concatenate([head, tail]), whole)
    block, after = draw_block(Mt19937State.seeded(7), 4, 500)
    assert np.array_equal(block.ravel(), whole)
    assert after.pos == 2000 - 3 * 624  # three whole regenerations of the key, 128 words into the fourth


def test_hash_stages_by_hand():
    # h(1): 1 -> ^>>16: 1 -> *0x7feb352d: 0x7feb352d -> ^>>15: 0x7febcafb -> *0x846ca68b: 0x6889f849
    #       -> ^>>16: 0x688990c0
    assert scalar_hash(1) == 0x688990C0
    assert int(hash32(np.array([1], dtype=np.uint32))[0]) == 0x688990C0
    assert int(hash32(np.array([0], dtype=np.uint32))[0]) == 0


def test_ctrhash_matches_the_vector_file_and_the_scalar_hash():
    table = json.loads((VECTORS / "ctrhash32.json").read_text())
    example = table["worked_example"]
    assert int(example["base_stages"][-1], 16) == scalar_hash(1)
    assert example["u"] == scalar_ctrhash(1, 0, 1)
    for seed, step, k, u, uniform in table["vectors"]:
        assert scalar_ctrhash(seed, step, k) == u
        assert int(ctrhash_raw(seed, step, k + 1)[k]) == u
        assert float(ctrhash_uniforms(seed, step, k + 1)[k]) == uniform


def test_ctrhash_vectorised_over_steps_equals_one_step_at_a_time():
    steps = np.array([0, 1, 2, 2**32 - 1, 99], dtype=np.uint64)
    block = ctrhash_uniforms(42, steps, 50)
    for row, step in zip(block, steps, strict=True):
        assert np.array_equal(row, ctrhash_uniforms(42, int(step), 50))
    assert block.dtype == np.float32
    assert block.min() >= 0.0 and block.max() < 1.0


def test_ctrhash_state_wraps_and_draws_blocks():
    state = CtrHashState(5, 2**32 - 2)
    block, after = state.uniforms(3, 10)
    assert after.step == 1
    assert np.array_equal(block[2], ctrhash_uniforms(5, 0, 10))
    block2, after2 = draw_block(CtrHashState(5, 0), 2, 10)
    assert np.array_equal(block2[1], ctrhash_uniforms(5, 1, 10)) and after2.step == 2


def test_ctrhash_is_uniform_enough():
    uniforms = ctrhash_uniforms(3, np.arange(200, dtype=np.uint64), 960).ravel()
    counts, _ = np.histogram(uniforms, bins=16, range=(0, 1))
    expected = len(uniforms) / 16
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 40  # 15 degrees of freedom: p < 0.001 above ~37.7
    assert abs(float(np.corrcoef(uniforms[:-1], uniforms[1:])[0, 1])) < 0.01


def test_stream_needs_exactly_one_of_seed_or_state():
    with pytest.raises(ValueError):
        Mt19937Stream()
    with pytest.raises(ValueError):
        Mt19937Stream(1, Mt19937State.seeded(1))
