"""The bit-exact reference inference of the spiking rate controller (``docs/network.md``).

Every active axis' pathways are laid out flat, in the generator's draw order (axes roll, pitch, yaw; within
an axis P, I, D; within a pathway unit 0…N−1), so one step is a handful of element-wise f32 operations on
arrays of all units at once. The equations live in the mechanism modules:

- ``encoder_ref``: input scaling and the stochastic encoder,
- ``iwta_ref``: the integral pathway's threshold adaptation and pair-driven input current,
- ``lif_ref``: the CUBA-LIF update with soft reset,
- ``readout_ref``: the sequential readout sum, the leaky integrator and the output scaling.

A run is processed in blocks of steps: what depends on no state (the inputs, the uniforms, the encoder,
the P/D input currents) is computed for the whole block at once; the per-step loop only advances the
counters and neurons; the readout sums of the block are one ``np.add.accumulate`` per pathway and the
leaky integrator a short loop over steps. ``step`` is a block of one step, so there is one code path.

Reset (``armed`` false at a step): before that step c, v, t, s and y are zeroed and θ set to θ0, the
pathway inputs are u = 0, and the step still draws its uniforms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from training.snn import encoder_ref, iwta_ref, lif_ref, readout_ref
from training.snn.params import ARRAY_FIELDS, AXES, TERMS, InputKind, NetworkParams, RngKind
from training.snn.rng import CtrHashState, CtrHashStratState, Mt19937State, RngState, draw_block

F32 = np.float32
BLOCK_STEPS = 2048  # bounds the memory of a run (a block of 960 units is ~8 MB per array)


@dataclass(frozen=True)
class Segment:
    """One pathway of one active axis in the flat layout: units [start, stop)."""

    axis: int
    term: int
    start: int
    stop: int

    @property
    def name(self) -> str:
        return f"{AXES[self.axis]}_{TERMS[self.term]}"


@dataclass(frozen=True)
class Layout:
    """The parameters of every active pathway concatenated in draw order, ready for element-wise steps."""

    segments: tuple[Segment, ...]
    unit_segment: np.ndarray  # [n] index of each unit's segment
    enc_offset: np.ndarray
    enc_slope: np.ndarray
    w_in: np.ndarray
    decay_i: np.ndarray
    decay_v: np.ndarray
    theta0: np.ndarray
    thresh_add: np.ndarray
    counter_bound: np.ndarray
    w_out: np.ndarray
    iwta_units: np.ndarray  # [n_iwta] flat indices of units in IWTA pathways
    iwta_partners: np.ndarray  # [n_iwta] flat index of each one's pair partner
    input_scale: tuple[float, ...]  # per segment, f64
    input_kind: tuple[InputKind, ...]  # per segment
    tau: np.ndarray  # [n_segments] f32
    gain: np.ndarray
    out_scale: np.ndarray

    @property
    def n_units(self) -> int:
        return len(self.w_in)

    def segment(self, axis: int, term: int) -> Segment:
        for seg in self.segments:
            if seg.axis == axis and seg.term == term:
                return seg
        raise KeyError(f"axis {AXES[axis]} does not run in this network")


def build_layout(params: NetworkParams) -> Layout:
    segments, arrays = [], {name: [] for name in ARRAY_FIELDS}
    unit_segment, iwta_units, iwta_partners = [], [], []
    scales, kinds, taus, gains, outs = [], [], [], [], []
    start = 0
    for axis in params.active_axes():
        pset = params.for_axis(axis)
        for term_index, term in enumerate(TERMS):
            pw = pset.pathway(term)
            n = pw.n_units
            segments.append(Segment(axis, term_index, start, start + n))
            for name in ARRAY_FIELDS:
                arrays[name].append(getattr(pw, name))
            unit_segment.append(np.full(n, len(segments) - 1))
            if params.iwta_mask >> term_index & 1:
                iwta_units.append(start + np.arange(n))
                iwta_partners.append(start + iwta_ref.partner_index(n))
            scales.append(pw.input_scale)
            kinds.append(params.input_kind[term_index])
            taus.append(pw.tau)
            gains.append(pw.gain)
            outs.append(pw.out_scale)
            start += n
    flat = {key: np.concatenate(values).astype(F32) for key, values in arrays.items()}
    empty = np.zeros(0, dtype=np.int64)
    return Layout(
        segments=tuple(segments),
        unit_segment=np.concatenate(unit_segment),
        **flat,
        iwta_units=np.concatenate(iwta_units) if iwta_units else empty,
        iwta_partners=np.concatenate(iwta_partners) if iwta_partners else empty,
        input_scale=tuple(scales),
        input_kind=tuple(kinds),
        tau=np.asarray(taus, dtype=F32),
        gain=np.asarray(gains, dtype=F32),
        out_scale=np.asarray(outs, dtype=F32),
    )


@dataclass(frozen=True)
class NetworkState:
    """Everything that evolves, flat in the layout's order (use ``pathway`` for one axis and term).

    c, v, t, theta, s: [n_units] f32 per unit; y: [n_segments] f32 per pathway; rng: the generator state.
    The arrays are private read-only f32 copies, so a state can be kept and stepped from again.
    """

    c: np.ndarray
    v: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    s: np.ndarray
    y: np.ndarray
    rng: RngState

    def __post_init__(self) -> None:
        for name in ("c", "v", "t", "theta", "s", "y"):
            frozen = np.array(getattr(self, name), dtype=F32)
            frozen.setflags(write=False)
            object.__setattr__(self, name, frozen)

    def pathway(self, layout: Layout, axis: int, term: int) -> dict[str, np.ndarray]:
        seg = layout.segment(axis, term)
        index = layout.segments.index(seg)
        part = slice(seg.start, seg.stop)
        return {
            "c": self.c[part],
            "v": self.v[part],
            "t": self.t[part],
            "theta": self.theta[part],
            "s": self.s[part],
            "y": self.y[index],
        }


def initial_rng_state(params: NetworkParams) -> RngState:
    if params.rng_kind == RngKind.MT19937:
        return Mt19937State.seeded(params.rng_seed)
    if params.rng_kind == RngKind.CTRHASH32S:
        return CtrHashStratState(params.rng_seed & 0xFFFFFFFF, 0)
    return CtrHashState(params.rng_seed & 0xFFFFFFFF, 0)


@dataclass
class ReferenceTrace:
    """The outputs of a run. Per step and axis (roll, pitch, yaw) and term (p, i, d):

    terms [T, 3, 3] f32 (0 for axes that do not run), li [T, 3, 3] f32 (the readout state y before gain),
    enc_count / hid_count [T, 3, 3] int32 (encoder and LIF spikes per pathway); with ``keep_spikes``
    enc / hid [T, n_units] bool in the layout's order (see ``spikes``).
    """

    layout: Layout
    terms: np.ndarray
    li: np.ndarray
    enc_count: np.ndarray
    hid_count: np.ndarray
    enc: np.ndarray | None = None
    hid: np.ndarray | None = None
    final_state: NetworkState | None = field(default=None, repr=False)

    def spikes(self, which: str, axis: int, term: int) -> np.ndarray:
        """[T, N] bool spikes of one pathway; ``which`` is "enc" or "hid" (needs ``keep_spikes``)."""
        trains = self.enc if which == "enc" else self.hid
        if trains is None:
            raise ValueError("this run did not keep spike trains (run with keep_spikes=True)")
        seg = self.layout.segment(axis, term)
        return trains[:, seg.start : seg.stop]


class ReferenceNetwork:
    """The network of ``params`` with its flat layout; the state is explicit and passed in and out."""

    def __init__(self, params: NetworkParams) -> None:
        self.params = params
        self.layout = build_layout(params)

    @property
    def draws_per_step(self) -> int:
        """Generator words one step consumes: one per unit, or one per pathway for ctrhash32s."""
        if self.params.rng_kind == RngKind.CTRHASH32S:
            return len(self.layout.segments)
        return self.layout.n_units

    def initial_state(self) -> NetworkState:
        lay = self.layout
        zeros = np.zeros(lay.n_units, dtype=F32)  # NetworkState copies each array
        return NetworkState(
            zeros,
            zeros,
            zeros,
            lay.theta0,
            zeros,
            np.zeros(len(lay.segments), F32),
            initial_rng_state(self.params),
        )

    def step(
        self, state: NetworkState, setpoint, measured, armed: bool = True
    ) -> tuple[np.ndarray, NetworkState, ReferenceTrace]:
        """One control step: setpoint[3] and measured[3] (deg/s) -> (terms [3 axes, 3 terms] f32, the new
        state, the step's one-row trace with its spikes). Pure: ``state`` is not modified."""
        trace = self.run_from(
            state,
            np.asarray(setpoint, dtype=F32).reshape(1, 3),
            np.asarray(measured, dtype=F32).reshape(1, 3),
            np.asarray([armed], dtype=bool),
            keep_spikes=True,
        )
        return trace.terms[0], trace.final_state, trace

    def run(self, setpoint, measured, armed=None, keep_spikes: bool = False) -> ReferenceTrace:
        """A run from the initial state: setpoint, measured [T, 3] f32 deg/s, armed [T] bool (default all)."""
        return self.run_from(self.initial_state(), setpoint, measured, armed, keep_spikes)

    def run_from(
        self, state: NetworkState, setpoint, measured, armed=None, keep_spikes: bool = False
    ) -> ReferenceTrace:
        setpoint = np.asarray(setpoint, dtype=F32)
        measured = np.asarray(measured, dtype=F32)
        if setpoint.ndim != 2 or setpoint.shape[1] != 3 or measured.shape != setpoint.shape:
            raise ValueError(
                f"setpoint and measured must both be [T, 3]; got {setpoint.shape} and {measured.shape}"
            )
        n_steps = len(setpoint)
        armed = np.ones(n_steps, dtype=bool) if armed is None else np.asarray(armed, dtype=bool)
        if armed.shape != (n_steps,):
            raise ValueError(f"armed must have shape ({n_steps},), got {armed.shape}")
        blocks = []
        for begin in range(0, n_steps, BLOCK_STEPS):
            end = min(begin + BLOCK_STEPS, n_steps)
            block, state = _run_block(
                self.layout, state, setpoint[begin:end], measured[begin:end], armed[begin:end], keep_spikes
            )
            blocks.append(block)
        return _assemble(self.layout, blocks, n_steps, keep_spikes, state)


def run(params: NetworkParams, setpoint, measured, armed=None, keep_spikes: bool = False) -> ReferenceTrace:
    """``ReferenceNetwork(params).run(...)``."""
    return ReferenceNetwork(params).run(setpoint, measured, armed, keep_spikes)


# ------------------------------------------------------------------------------------------------ internals


def _block_inputs(lay: Layout, setpoint: np.ndarray, measured: np.ndarray, armed: np.ndarray) -> np.ndarray:
    """x per step and segment [T, n_segments]; u = 0 on reset steps."""
    columns = []
    for seg, scale, kind in zip(lay.segments, lay.input_scale, lay.input_kind, strict=True):
        u = encoder_ref.pathway_input(setpoint[:, seg.axis], measured[:, seg.axis], kind)
        u = np.where(armed, u, F32(0.0)).astype(F32)
        columns.append(encoder_ref.scale_input(u, scale))
    return np.stack(columns, axis=1)


def _run_block(lay, state, setpoint, measured, armed, keep_spikes):
    n_steps = len(setpoint)
    pathway_units = tuple(seg.stop - seg.start for seg in lay.segments)
    uniforms, rng_after = draw_block(state.rng, n_steps, lay.n_units, pathway_units)
    x_units = _block_inputs(lay, setpoint, measured, armed)[:, lay.unit_segment]
    enc = encoder_ref.encode(x_units, lay.enc_slope, lay.enc_offset, uniforms)
    currents = iwta_ref.plain_current(enc, lay.w_in)
    iw, iq = lay.iwta_units, lay.iwta_partners
    if len(iw):
        currents[:, iw] = iwta_ref.iwta_current(enc[:, iw], enc[:, iq], lay.w_in[iw])
    enc_iw = enc[:, iw].astype(F32)
    enc_iq = enc[:, iq].astype(F32)
    bound, theta0_iw, k_iw = lay.counter_bound[iw], lay.theta0[iw], lay.thresh_add[iw]

    c, v, theta = state.c.copy(), state.v.copy(), state.theta.copy()
    counter = state.t[iw].copy()
    counters_all = state.t.copy()
    hid = np.empty((n_steps, lay.n_units), dtype=bool)
    reset_steps = ~armed
    for step in range(n_steps):
        if reset_steps[step]:
            c[:] = 0.0
            v[:] = 0.0
            counter[:] = 0.0
            theta[:] = lay.theta0
        if len(iw):
            counter = iwta_ref.counter_step(counter, enc_iw[step], enc_iq[step], bound)
            theta[iw] = iwta_ref.threshold(theta0_iw, k_iw, counter)
        c, v, hid[step] = lif_ref.lif_step(c, v, currents[step], lay.decay_i, lay.decay_v, theta)
    if reset_steps.any():
        counters_all[:] = 0.0  # a reset zeroes every counter; the IWTA ones are written back below
    counters_all[iw] = counter

    acc = np.stack(
        [
            readout_ref.readout_sum(lay.w_out[s.start : s.stop], hid[:, s.start : s.stop])
            for s in lay.segments
        ],
        axis=1,
    )
    y = state.y.copy()
    li = np.empty_like(acc)
    for step in range(n_steps):
        if reset_steps[step]:
            y[:] = 0.0
        li[step] = y = readout_ref.leaky_step(y, acc[step], lay.tau)
    block = {
        "li": li,
        "terms": readout_ref.output_term(li, lay.gain, lay.out_scale),
        "enc_count": _segment_counts(lay, enc),
        "hid_count": _segment_counts(lay, hid),
        "enc": enc if keep_spikes else None,
        "hid": hid if keep_spikes else None,
    }
    last_spikes = hid[-1].astype(F32) if n_steps else state.s
    new_state = NetworkState(c, v, counters_all, theta, last_spikes, y, rng_after)
    return block, new_state


def _segment_counts(lay: Layout, spikes: np.ndarray) -> np.ndarray:
    return np.stack([spikes[:, s.start : s.stop].sum(axis=1) for s in lay.segments], axis=1).astype(np.int32)


def _scatter(lay: Layout, per_segment: np.ndarray, dtype) -> np.ndarray:
    """[T, n_segments] -> [T, 3 axes, 3 terms], zeros for axes that do not run."""
    out = np.zeros((len(per_segment), 3, 3), dtype=dtype)
    for index, seg in enumerate(lay.segments):
        out[:, seg.axis, seg.term] = per_segment[:, index]
    return out


def _assemble(lay, blocks, n_steps, keep_spikes, final_state) -> ReferenceTrace:
    def joined(key, dtype, width):
        if not blocks:
            return np.zeros((0, width), dtype=dtype)
        return np.concatenate([b[key] for b in blocks], axis=0)

    n_seg = len(lay.segments)
    return ReferenceTrace(
        layout=lay,
        terms=_scatter(lay, joined("terms", F32, n_seg), F32),
        li=_scatter(lay, joined("li", F32, n_seg), F32),
        enc_count=_scatter(lay, joined("enc_count", np.int32, n_seg), np.int32),
        hid_count=_scatter(lay, joined("hid_count", np.int32, n_seg), np.int32),
        enc=joined("enc", bool, lay.n_units) if keep_spikes else None,
        hid=joined("hid", bool, lay.n_units) if keep_spikes else None,
        final_state=final_state,
    )
