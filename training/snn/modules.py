"""``SpikingRateController``: the three pathways of every trained axis, run over time with BPTT.

Per axis a and step, for each pathway p ∈ {P, I, D} (``docs/network.md`` is the definition; the equations
of each mechanism are in its module)::

    u_p   = r − m  (error)  or  m  (measurement)          per the pathway's input kind
    x_p   = f32(f64(u_p)·S_p)                             input scaling, float64 as on the deck
    e     = encoder(x_p)                                  encoder.py, stateless: whole window at once
    I, Δt = e·w  or  IWTA (e + e_q)·w, e_q − e            iwta.py for pathways in the IWTA mask
    θ     = θ0  or  θ0 + k·clamp(t + Δt, ±B)              iwta.py, in the time loop
    s     = CUBA-LIF(I, θ)                                lif.py, in the time loop
    term  = (LI(Σ wo·s)·g)·O                              readout.py

Every pathway of every axis is concatenated into one unit axis, so each step is a handful of vectorised
ops on a [batch, axes, units] tensor. Inputs and outputs are time-first: [T, B, A] in, [T, B, A, 3] out.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import torch
from torch import nn

from training.snn.derivative import lag_steps, matched_input_weight
from training.snn.encoder import encode, pair_partner
from training.snn.fused import WindowLayout, encoder_lif_window
from training.snn.iwta import adapted_threshold, counter_step
from training.snn.lif import LifState, lif_step
from training.snn.params import AXES, TERMS, InputKind, NetworkParams, ParamSet, RngKind
from training.snn.pathway import Pathway
from training.snn.readout import leaky_readout, scale_output
from training.snn.rng import stratum_offsets

NEURONS_PER_GROUP = {"p": 2, "i": 2, "d": 4}
DEFAULT_GROUPS = {"p": 40, "i": 40, "d": 40}
AUTHORS_OUT_SCALE = {"p": -12000.0, "i": -10000.0, "d": -10000.0}


class ControllerState(NamedTuple):
    """Network state between windows: LIF current and voltage, IWTA counters [B, A, N]; readouts [B, A, 3]."""

    current: torch.Tensor
    voltage: torch.Tensor
    counter: torch.Tensor
    readout: torch.Tensor

    def detach(self) -> ControllerState:
        return ControllerState(*(x.detach() for x in self))


class SpikingRateController(nn.Module):
    """The network for the axes ``axes`` (indices into ``AXES``), one parameter set per axis."""

    def __init__(
        self,
        axes: tuple[int, ...] = (0, 1, 2),
        groups: Mapping[str, int] = DEFAULT_GROUPS,
        input_kind: tuple[InputKind, InputKind, InputKind] = (InputKind.ERROR,) * 3,
        iwta_mask: int = 0b010,
        surrogate_alpha: float = 2.0,
        detach_reset: bool = True,
        train_thresholds: bool = False,
        stratified_draws: bool = False,
        fused: bool = True,
    ) -> None:
        super().__init__()
        if not axes or sorted(set(axes)) != list(axes) or not set(axes) <= {0, 1, 2}:
            raise ValueError(f"axes must be increasing indices into {AXES}, got {axes}")
        self.axes = tuple(axes)
        self.groups = {t: int(groups[t]) for t in TERMS}
        self.input_kind = tuple(InputKind(k) for k in input_kind)
        self.iwta_mask = int(iwta_mask)
        self.surrogate_alpha = float(surrogate_alpha)
        self.detach_reset = bool(detach_reset)
        self.fused = bool(fused)  # False: the composed reference path (same values, autograd per op)
        n_sets = len(self.axes)
        self.pathways = nn.ModuleDict(
            {
                t: Pathway(
                    n_pairs=self.groups[t] * NEURONS_PER_GROUP[t] // 2,
                    n_sets=n_sets,
                    iwta=bool(self.iwta_mask >> k & 1),
                    derivative_groups=self.groups[t] if t == "d" else 0,
                    train_thresholds=train_thresholds,
                )
                for k, t in enumerate(TERMS)
            }
        )
        unit_pathway = torch.cat([torch.full((self.pathways[t].n_units,), k) for k, t in enumerate(TERMS)])
        self.register_buffer("unit_pathway", unit_pathway)
        self.register_buffer("unit_membership", nn.functional.one_hot(unit_pathway, 3).float())
        iwta_units = torch.cat(
            [
                torch.full((self.pathways[t].n_units,), float(self.iwta_mask >> k & 1))
                for k, t in enumerate(TERMS)
            ]
        )
        self.register_buffer("iwta_units", iwta_units)
        # ctrhash32s: one uniform per pathway and step, shifted per pair by the Weyl offsets (rng.py).
        self.stratified_draws = bool(stratified_draws)
        offsets = [
            torch.from_numpy(stratum_offsets(self.pathways[t].n_units // 2)).repeat_interleave(2)
            for t in TERMS
        ]
        self.register_buffer("unit_stratum_offset", torch.cat(offsets), persistent=False)

    @property
    def n_units(self) -> int:
        return int(self.unit_pathway.numel())

    def initial_state(self, batch: int) -> ControllerState:
        device = self.unit_pathway.device
        shape = (batch, len(self.axes), self.n_units)
        zeros = torch.zeros(shape, device=device)
        return ControllerState(
            zeros, zeros.clone(), zeros.clone(), torch.zeros(batch, len(self.axes), 3, device=device)
        )

    def _concatenated(self) -> dict[str, torch.Tensor]:
        per_pathway = [self.pathways[t].unit_arrays() for t in TERMS]
        return {name: torch.cat([arrays[name] for arrays in per_pathway], dim=-1) for name in per_pathway[0]}

    def _per_set(self, name: str) -> torch.Tensor:
        return torch.stack([getattr(self.pathways[t], name) for t in TERMS], dim=-1)  # [A, 3]

    def forward(
        self,
        setpoint: torch.Tensor,
        measured: torch.Tensor,
        state: ControllerState | None = None,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, ControllerState]:
        """Run T steps. ``setpoint``, ``measured``: [T, B, A] float32 (deg/s, the rate loop's convention).

        Returns the terms [T, B, A, 3] (P, I, D in command units) and the state after the last step."""
        if setpoint.shape != measured.shape or setpoint.ndim != 3 or setpoint.shape[2] != len(self.axes):
            raise ValueError(
                f"setpoint and measured must be [T, B, {len(self.axes)}], got {tuple(setpoint.shape)}"
                f" and {tuple(measured.shape)}"
            )
        batch = setpoint.shape[1]
        state = self.initial_state(batch) if state is None else state
        arrays = self._concatenated()

        error = setpoint - measured
        raw = torch.stack(
            [measured if k == InputKind.MEASUREMENT else error for k in self.input_kind], dim=-1
        )
        scaled = (raw.double() * self._per_set("input_scale")).float()  # [T, B, A, 3]
        readout_weights = arrays["w_out"].unsqueeze(-1) * self.unit_membership  # [A, N, 3]
        sums = self._readout_sums_fused if self.fused else self._readout_sums_composed
        acc, current, voltage, counter = sums(scaled, arrays, readout_weights, state, generator)
        y, last_y = leaky_readout(acc, state.readout, self._per_set("tau"))
        terms = scale_output(y, self._per_set("gain"), self._per_set("out_scale"))
        return terms, ControllerState(current, voltage, counter, last_y)

    def _readout_sums_fused(self, scaled, arrays, readout_weights, state, generator):
        """Readout sums [T, B, A, 3] and the final LIF and counter state, as one autograd node (fused.py)."""
        layout = WindowLayout(
            self.unit_membership,
            self.iwta_units,
            self.unit_stratum_offset if self.stratified_draws else None,
            self.surrogate_alpha,
            self.detach_reset,
        )
        uniforms = self._draws(scaled.shape[:-1], generator)
        lif_state = (state.current, state.voltage, state.counter)
        return encoder_lif_window(layout, scaled, uniforms, arrays, readout_weights, *lif_state)

    def _readout_sums_composed(self, scaled, arrays, readout_weights, state, generator):
        """The same as ``_readout_sums_fused``, composed from the mechanism modules under autograd: the
        reference the fused node is tested against (same draws, same values)."""
        x_units = scaled.index_select(-1, self.unit_pathway)  # [T, B, A, N]
        uniforms = self._uniforms(x_units.shape, generator)
        encoded = encode(x_units, arrays["enc_offset"], arrays["enc_slope"], uniforms, self.surrogate_alpha)
        partner = pair_partner(encoded)
        iwta = self.iwta_units
        input_current = (encoded + iwta * partner) * arrays["w_in"]
        drift = iwta * (partner - encoded)

        theta0, thresh_add, bound = arrays["theta0"], arrays["thresh_add"], arrays["counter_bound"]
        decay_i, decay_v = arrays["decay_i"], arrays["decay_v"]
        lif = LifState(state.current, state.voltage)
        counter = state.counter
        spikes = []
        for current_t, drift_t in zip(input_current.unbind(0), drift.unbind(0), strict=True):
            counter = counter_step(counter, drift_t, bound)
            theta = adapted_threshold(theta0, thresh_add, counter)
            spike_t, lif = lif_step(
                lif, current_t, decay_i, decay_v, theta, self.surrogate_alpha, self.detach_reset
            )
            spikes.append(spike_t)
        acc = torch.einsum("tban,anp->tbap", torch.stack(spikes), readout_weights)
        return acc, lif.current, lif.voltage, counter

    def _draws(self, batch_shape: torch.Size, generator: torch.Generator | None) -> torch.Tensor:
        """The window's torch uniforms [T, B, A, N], or [T, B, A, 3] (one per pathway) when stratified."""
        per_step = len(TERMS) if self.stratified_draws else self.n_units
        return torch.rand((*batch_shape, per_step), generator=generator, device=self.unit_pathway.device)

    def _uniforms(self, shape: torch.Size, generator: torch.Generator | None) -> torch.Tensor:
        """Encoder uniforms [T, B, A, N]: independent, or (stratified) U = frac(u_pathway + c_pair)."""
        draws = self._draws(shape[:-1], generator)
        if not self.stratified_draws:
            return draws
        shifted = draws.index_select(-1, self.unit_pathway) + self.unit_stratum_offset
        return torch.where(shifted >= 1.0, shifted - 1.0, shifted)

    def to_params(
        self, rng_kind: RngKind = RngKind.CTRHASH32, rng_seed: int = 1, model_id: bytes = bytes(16)
    ):
        """The deployed parameters (one parameter set per trained axis) as ``NetworkParams``."""
        sets = tuple(
            ParamSet(*(self.pathways[t].export(index) for t in TERMS)) for index in range(len(self.axes))
        )
        axis_param_set = [0, 0, 0]
        for index, axis in enumerate(self.axes):
            axis_param_set[axis] = index
        return NetworkParams(
            param_sets=sets,
            axis_param_set=tuple(axis_param_set),
            axis_mask=sum(1 << a for a in self.axes),
            iwta_mask=self.iwta_mask,
            input_kind=self.input_kind,
            rng_kind=rng_kind,
            rng_seed=rng_seed,
            model_id=model_id,
        )

    @classmethod
    def from_params(cls, params: NetworkParams, **options) -> SpikingRateController:
        """A controller holding ``params`` (each active axis gets its own copy of its parameter set).

        Raises ValueError when the arrays do not follow the pair layout this module trains."""
        n_p, n_i, n_d = params.n_units
        if n_d % 4:
            raise ValueError(f"the D pathway has {n_d} units; its fast/slow layout needs a multiple of 4")
        groups = {"p": n_p // 2, "i": n_i // 2, "d": n_d // 4}
        axes = tuple(params.active_axes())
        options.setdefault("stratified_draws", params.rng_kind == RngKind.CTRHASH32S)
        model = cls(axes, groups, params.input_kind, params.iwta_mask, **options)
        for index, axis in enumerate(axes):
            param_set = params.for_axis(axis)
            for t in TERMS:
                model.pathways[t].load(index, param_set.pathway(t), f"{AXES[axis]} {t.upper()}")
        return model


def init_from_pid(
    model: SpikingRateController,
    gains: Mapping[str, object],
    rate_hz: float = 500.0,
    seed: int = 0,
    jitter: float = 0.02,
    quiet_encoders: tuple[str, ...] = (),
) -> None:
    """Set every parameter so that, on average, each pathway reproduces its PID term at the start.

    With the authors' encoder (α = 0.5, β = 0.7) and input scale S, a pair's firing-rate difference is
    G·u with G = 2β·S (u in deg/s) while |x| < 0.5/β. Matching the mean output to the PID (k_p, k_i, k_d,
    iLimit from ``gains[axis]``, objects with those attributes) gives, per parameter set:

    - P: relay neurons (w = θ0 = 1, decays ≈ 0): ΣW_out = k_p / (g·O·G).
    - I: w = 0.4, δi ≈ 0, δv ≈ 0.97, τ = 0.9; counter bound B = 2|β·S|·rate·iLimit, reached exactly when the
      integrated error reaches iLimit, and k = θ0/B. Both neurons of a pair get the mean current
      ρ·θ0 with ρ = 2α·w/θ0 and fire at ρ/(1 ∓ u) (capped at 1) for u = t/B, so the pair's rate
      difference is 2ρ·u/(1 − u²): slope 2ρ at u = 0, and 1 − ρ/2 at the bound, where the losing neuron
      still fires at ρ/2 (``param_table`` module docstring). ρ = 0.4 makes both 0.8, so a single ΣW_out
      gives the PID's small-signal gain k_i and its limit k_i·iLimit; ΣW_out is set so that
      ``param_table.integral_saturation`` equals k_i·iLimit: the saturation tie. δv < 1 bounds the
      voltage the winning neuron (θ = 0 at the bound, firing every step) piles up at c̄/(1 − δv), so it
      stops as soon as the input turns; the leak takes the same (1 − δv)/2 of rate from both neurons
      of a pair, so it leaves the difference alone. With τ = 0.9 (a 10-step readout) the I term then
      recovers from saturation within ~5 % of the PID's time (``docs/experiments.md``, windup).
    - D: fast δi ≈ 0, slow δi = 0.8 with DC-matched weights (derivative.py); the slow group lags by L steps
      and ΣW_out = k_d·rate / (g·O·G·L).

    Pathways in ``quiet_encoders`` (P or D only: the integral needs the constant drive of α = 0.5) get
    α = 0, β = 1.4 instead: the same rate difference β·x for |x| < 1/β, with no spikes at all at zero
    input, so much less sampling noise at small errors.

    A small seeded jitter on the decays breaks the symmetry between neurons."""
    if "i" in quiet_encoders or not set(quiet_encoders) <= {"p", "d"}:
        raise ValueError(f"quiet_encoders may name p and d only, got {quiet_encoders}")
    generator = torch.Generator().manual_seed(seed)
    from training.snn.param_table import integral_saturation  # param_table's formula is the tie's one

    alpha, beta, slow_decay = 0.5, 0.7, 0.8
    integral_rate, integral_decay_v, integral_tau = 0.4, 0.97, 0.9  # I pathway (docstring)
    with torch.no_grad():
        for index, axis in enumerate(model.axes):
            g = gains[AXES[axis]]
            for t in TERMS:
                path = model.pathways[t]
                kind = model.input_kind[TERMS.index(t)]
                scale = 0.005 if kind == InputKind.MEASUREMENT else -0.005
                rate_gain = 2.0 * beta * -0.005  # per deg/s of error, for either input kind
                out_scale = AUTHORS_OUT_SCALE[t]
                n = path.n_units

                def jittered(value: float, down: bool, shape=(n,)) -> torch.Tensor:
                    noise = torch.rand(shape, generator=generator) * jitter
                    return torch.full(shape, value) - noise if down else torch.full(shape, value) + noise

                path.input_scale[index] = scale
                quiet = t in quiet_encoders
                path.enc_offset[index] = 0.0 if quiet else alpha
                path.enc_slope[index] = 2.0 * beta if quiet else beta
                path.theta0[index] = 1.0
                path.gain[index] = 1.0
                path.out_scale[index] = out_scale
                if t == "p":
                    path.w_in[index] = 1.0
                    path.decay_i[index] = jittered(0.0, down=False)
                    path.decay_v[index] = jittered(0.0, down=False)
                    path.tau[index] = 0.5
                    total = g.kp / (out_scale * rate_gain)
                    path.w_out[index] = total / path.n_pairs
                elif t == "i":
                    bound = abs(rate_gain) * rate_hz * g.i_limit
                    path.w_in[index] = integral_rate / (2.0 * alpha)  # ρ = 2α·w/θ0 (θ0 = 1)
                    path.decay_i[index] = jittered(0.0, down=False)
                    path.decay_v[index] = jittered(integral_decay_v, down=True)
                    path.thresh_add[index] = 1.0 / bound
                    path.tau[index] = integral_tau
                    path.w_out[index] = g.ki * g.i_limit / abs(out_scale) / path.n_pairs
                else:
                    half = path.n_pairs // 2
                    # Slow pairs: jitter per pair, each input weight matched to its own decay: the fast and
                    # slow groups must have equal DC gains or a constant input leaks through.
                    fast = torch.zeros(half)  # w = 1 = θ0: every encoder spike relays at once
                    slow = jittered(slow_decay, down=False, shape=(half,))
                    pair_decay = torch.cat([fast, slow])
                    path.decay_i[index] = pair_decay.repeat_interleave(2)
                    path.decay_v[index] = 1.0
                    path.w_in[index] = torch.tensor([matched_input_weight(float(d)) for d in pair_decay])
                    path.tau[index] = 0.9
                    total = g.kd * rate_hz / (out_scale * rate_gain * lag_steps(slow_decay))
                    path.w_out[index] = max(total, 1e-3) / half
        # Without IWTA the counters never move and the pathway has no saturation to tie (I_sat = 0).
        limits = torch.tensor([gains[AXES[a]].ki * gains[AXES[a]].i_limit for a in model.axes])
        saturation = integral_saturation(model)
        tie = torch.where(saturation > 0, limits / saturation.clamp(min=1e-12), torch.ones_like(limits))
        model.pathways["i"].w_out.mul_(tie.unsqueeze(-1))


def axis_indices(names: str | list[str] | tuple[str, ...]) -> tuple[int, ...]:
    """'all' or axis names -> sorted indices into ``AXES``; raises ValueError naming a bad axis."""
    if isinstance(names, str):
        names = list(AXES) if names == "all" else [names]
    unknown = [n for n in names if n not in AXES]
    if unknown:
        raise ValueError(f"unknown axis {unknown[0]!r}; choose from {', '.join(AXES)} or all")
    return tuple(sorted({AXES.index(n) for n in names}))
