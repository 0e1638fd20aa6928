"""The encoder's uniform random numbers: the two generators of ``docs/network.md`` ("Random numbers").

**mt19937** (the authors'): one MT19937 stream (Matsumoto & Nishimura's 2002 reference algorithm),
seeded with ``init_genrand(seed mod 2³²)``::

    mt[0] = seed;  mt[i] = (1812433253 · (mt[i−1] ⊕ (mt[i−1] >> 30)) + i) mod 2³²,  i = 1…623

then tempered 32-bit outputs ``u`` in order, each mapped to ``U = f32(u · 2⁻³²)`` (product exact in
f64, one rounding to f32, so U can be exactly 1.0). The state is the 624-word key plus the position in
it; numpy's MT19937 bit generator produces the raw stream once it is given that key (its own seeding is
different, so the key is computed here).

**ctrhash32** (this project's default): counter-based, every draw is a pure function of
(seed, step s, draw index k)::

    h(x):  x ^= x >> 16;  x *= 0x7feb352d;  x ^= x >> 15;  x *= 0x846ca68b;  x ^= x >> 16   (mod 2³²)
    base_s = h(s ⊕ seed);   u = h(base_s + k · 0x9E3779B9);   U = f32((u >> 8) · 2⁻²⁴)  ∈ [0, 1)

The state is (seed, s); s is a u32 that wraps.

**ctrhash32s** (stratified): the ctrhash32 words of step s, but one draw per *pathway* instead of per unit
(draw index k = the pathway's position in the draw order), spread over the pathway's pairs by a fixed
golden-ratio (Weyl) offset; both units of pair p share their uniform::

    u_k    = f32((h(base_s + k · 0x9E3779B9) >> 8) · 2⁻²⁴)                one per pathway and step
    c_p    = f32(f64(p) · φ − floor(f64(p) · φ))      φ = (√5 − 1)/2 in f64, p = pair index 0…N/2−1
    U      = f32(u_k + c_p);  if U ≥ 1: U = f32(U − 1)                    units 2p and 2p+1 both use U

Every unit stays a Bernoulli(clip(b·x + a, 0, 1)) encoder, but the spike count of a polarity over the
pathway's pairs is within about ±1 of its mean (any run of consecutive pairs is evenly spread by the Weyl
offsets), and the two units of a pair differ only when U falls between their tuning values, so an IWTA
counter (which integrates e_q − e_j) takes no random walk at zero error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MT_N = 624
_U32 = np.uint32
_TWO_POW_M32 = 2.0**-32
_TWO_POW_M24 = np.float32(2.0**-24)
_GOLDEN_GAMMA = _U32(0x9E3779B9)


# ------------------------------------------------------------------------------------------------- mt19937


def init_genrand_key(seed: int) -> np.ndarray:
    """The MT19937 key after ``init_genrand(seed)`` (low 32 bits of the seed are used, as in C)."""
    key = np.empty(MT_N, dtype=np.uint32)
    word = int(seed) & 0xFFFFFFFF
    key[0] = word
    for i in range(1, MT_N):
        word = (1812433253 * (word ^ (word >> 30)) + i) & 0xFFFFFFFF
        key[i] = word
    return key


@dataclass(frozen=True)
class Mt19937State:
    """Serialisable MT19937 state: the 624-word key and how many words of it were used (624 = fresh)."""

    key: tuple[int, ...]
    pos: int

    @staticmethod
    def seeded(seed: int) -> Mt19937State:
        return Mt19937State(tuple(int(w) for w in init_genrand_key(seed)), MT_N)

    def to_json(self) -> dict:
        return {"kind": "mt19937", "key": list(self.key), "pos": self.pos}

    @staticmethod
    def from_json(data: dict) -> Mt19937State:
        key = tuple(int(w) for w in data["key"])
        if len(key) != MT_N or not 0 <= int(data["pos"]) <= MT_N:
            raise ValueError("an MT19937 state needs 624 key words and a position in 0..624")
        return Mt19937State(key, int(data["pos"]))


class Mt19937Stream:
    """A thin holder of an MT19937 state that hands out uniforms in order (``state`` is always current)."""

    def __init__(self, seed: int | None = None, state: Mt19937State | None = None) -> None:
        if (seed is None) == (state is None):
            raise ValueError("give exactly one of seed or state")
        state = Mt19937State.seeded(seed) if state is None else state
        self._bits = np.random.MT19937()
        self._bits.state = {
            "bit_generator": "MT19937",
            "state": {"key": np.asarray(state.key, dtype=np.uint32), "pos": state.pos},
        }

    @property
    def state(self) -> Mt19937State:
        raw = self._bits.state["state"]
        return Mt19937State(tuple(int(w) for w in raw["key"]), int(raw["pos"]))

    def raw(self, n: int) -> np.ndarray:
        """The next n tempered 32-bit outputs (uint32)."""
        return self._bits.random_raw(n).astype(np.uint32)

    def uniforms(self, n: int) -> np.ndarray:
        """The next n uniforms, ``f32(u · 2⁻³²)``."""
        return mt_uniforms_from_raw(self.raw(n))


def mt_uniforms_from_raw(raw: np.ndarray) -> np.ndarray:
    """``U = f32(u · 2⁻³²)``: the product is exact in f64; the cast to f32 rounds once, to nearest-even."""
    return (raw.astype(np.float64) * _TWO_POW_M32).astype(np.float32)


# ----------------------------------------------------------------------------------------------- ctrhash32


def hash32(x: np.ndarray) -> np.ndarray:
    """The 32-bit integer finaliser ``h`` of the module docstring, element-wise on a uint32 array."""
    x = np.asarray(x, dtype=np.uint32)
    x = x ^ (x >> _U32(16))
    x = x * _U32(0x7FEB352D)
    x = x ^ (x >> _U32(15))
    x = x * _U32(0x846CA68B)
    return x ^ (x >> _U32(16))


def ctrhash_raw(seed: int, steps: np.ndarray | int, n: int) -> np.ndarray:
    """Raw 32-bit words ``u`` for draws k = 0…n−1 of each step in ``steps``: shape [len(steps), n]
    (or [n] for a scalar step)."""
    scalar = np.ndim(steps) == 0
    step_words = np.atleast_1d(np.asarray(steps, dtype=np.uint64) & 0xFFFFFFFF).astype(np.uint32)
    base = hash32(step_words ^ _U32(int(seed) & 0xFFFFFFFF))
    offsets = np.arange(n, dtype=np.uint32) * _GOLDEN_GAMMA
    words = hash32(base[:, None] + offsets[None, :])
    return words[0] if scalar else words


def ctrhash_uniforms(seed: int, step: np.ndarray | int, n: int) -> np.ndarray:
    """Uniforms ``f32((u >> 8) · 2⁻²⁴)`` (exact) for draws 0…n−1 of one step or of an array of steps."""
    return (ctrhash_raw(seed, step, n) >> _U32(8)).astype(np.float32) * _TWO_POW_M24


@dataclass(frozen=True)
class CtrHashState:
    """The counter generator's whole state: the seed and the u32 index of the next network step."""

    seed: int
    step: int = 0

    def to_json(self) -> dict:
        return {"kind": "ctrhash32", "seed": self.seed, "step": self.step}

    @staticmethod
    def from_json(data: dict) -> CtrHashState:
        return CtrHashState(int(data["seed"]) & 0xFFFFFFFF, int(data["step"]) & 0xFFFFFFFF)

    def uniforms(self, n_steps: int, n: int) -> tuple[np.ndarray, CtrHashState]:
        """Uniforms [n_steps, n] for the next n_steps steps, and the state after them."""
        steps = (self.step + np.arange(n_steps, dtype=np.uint64)) & 0xFFFFFFFF
        advanced = CtrHashState(self.seed, (self.step + n_steps) & 0xFFFFFFFF)
        return ctrhash_uniforms(self.seed, steps, n), advanced


# ---------------------------------------------------------------------------------------------- ctrhash32s

GOLDEN_FRACTION = (5.0**0.5 - 1.0) / 2.0  # f64 0x3FE3C6EF372FE950


def stratum_offsets(n_pairs: int) -> np.ndarray:
    """``c_p = f32(frac(f64(p) · φ))`` for pairs p = 0…n_pairs−1 (f32)."""
    product = np.arange(n_pairs, dtype=np.float64) * GOLDEN_FRACTION
    return (product - np.floor(product)).astype(np.float32)


def stratified_uniforms(seed: int, steps: np.ndarray, pathway_units: tuple[int, ...]) -> np.ndarray:
    """Uniforms [len(steps), Σ pathway_units] of ctrhash32s: one ctrhash32 draw per pathway (in order),
    spread over its pairs (``stratum_offsets``), each pair's value repeated for both of its units."""
    base = ctrhash_uniforms(seed, np.asarray(steps), len(pathway_units))  # [T, n_pathways]
    one = np.float32(1.0)
    columns = []
    for k, n_units in enumerate(pathway_units):
        shifted = base[:, k : k + 1] + stratum_offsets(n_units // 2)[None, :]
        wrapped = np.where(shifted >= one, shifted - one, shifted).astype(np.float32)
        columns.append(np.repeat(wrapped, 2, axis=1))
    return np.concatenate(columns, axis=1)


@dataclass(frozen=True)
class CtrHashStratState:
    """The stratified generator's state: like ctrhash32's, the seed and the u32 index of the next step."""

    seed: int
    step: int = 0

    def to_json(self) -> dict:
        return {"kind": "ctrhash32s", "seed": self.seed, "step": self.step}

    @staticmethod
    def from_json(data: dict) -> CtrHashStratState:
        return CtrHashStratState(int(data["seed"]) & 0xFFFFFFFF, int(data["step"]) & 0xFFFFFFFF)

    def uniforms(self, n_steps: int, pathway_units: tuple[int, ...]) -> tuple[np.ndarray, CtrHashStratState]:
        steps = (self.step + np.arange(n_steps, dtype=np.uint64)) & 0xFFFFFFFF
        advanced = CtrHashStratState(self.seed, (self.step + n_steps) & 0xFFFFFFFF)
        return stratified_uniforms(self.seed, steps, pathway_units), advanced


RngState = Mt19937State | CtrHashState | CtrHashStratState


def draw_block(
    state: RngState, n_steps: int, n: int, pathway_units: tuple[int, ...] | None = None
) -> tuple[np.ndarray, RngState]:
    """The uniforms [n_steps, n] of the next n_steps network steps (n draws each), and the state after.
    The stratified generator needs the unit count of every active pathway in draw order (summing to n)."""
    if isinstance(state, CtrHashState):
        return state.uniforms(n_steps, n)
    if isinstance(state, CtrHashStratState):
        if pathway_units is None or sum(pathway_units) != n:
            raise ValueError("ctrhash32s draws need the unit count of every pathway, summing to n")
        return state.uniforms(n_steps, pathway_units)
    stream = Mt19937Stream(state=state)
    uniforms = stream.uniforms(n_steps * n).reshape(n_steps, n)
    return uniforms, stream.state
