"""What a NIR consumer's conventions cost, measured with our own reference mechanisms (``docs/nir.md``).

``replay_lif`` re-runs one pathway's CUBA-LIF neurons from its input currents under a named reset /
threshold rule, so every difference between a consumer's spikes and ours can be traced to its cause.
All rules share the current-first update ``c ← δi·c + I``, ``u = δv·v + c`` (f32, no FMA):

- ``ours``: ``s = u ≥ θ``; ``v = u − s·θ`` (docs/network.md, the reference);
- ``strict``: ``s = u > θ``; ``v = u − s·θ`` (NIR's ``v > v_threshold`` with our soft reset);
- ``strict_fma``: ``strict`` with ``c`` and ``u`` each one fused multiply-add, rounded once (Spyx: XLA
  contracts ``alpha·I + x`` and ``beta·V + I``; emulated in f64, where the f32 product is exact);
- ``zero``: ``s = u > θ``; ``v = 0 if s else u`` (NIR's reset to ``v_reset = 0``; snnTorch as imported);
- ``snntorch_subtract``: snnTorch 1.0.0 ``Synaptic(reset_mechanism="subtract", reset_delay=False)``:
  with ``ρ = [v_prev > θ]`` (the post-reset voltage of the previous step), ``u' = u − ρ·θ``,
  ``s = u' > θ``, ``v = u' − (s − ρ)·θ``. It equals ``strict`` except after a step that left ``v > θ``
  (a neuron driven above 2θ): there snnTorch compares ``u − θ`` with θ and fires less.

``zoh_params`` and ``without_iwta`` give the network a consumer computes when it integrates exactly
(exponential decays, ``mapping.zoh_equivalent``) or ignores the threshold adaptation, so the reference
inference itself measures those costs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from training.nir import mapping
from training.snn.params import TERMS, NetworkParams, ParamSet, PathwayParams

F32 = np.float32
RULES = ("ours", "strict", "strict_fma", "zero", "snntorch_subtract")


def replay_lif(current: np.ndarray, decay_i, decay_v, theta, rule: str = "ours") -> dict[str, np.ndarray]:
    """Spikes [T, N] bool under ``rule``, plus per-step counts of the events where rules part:
    ``equal`` (u == θ exactly: ≥ and > disagree) and ``over`` (v ≥ θ after the reset)."""
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}; expected one of {RULES}")
    current = np.asarray(current, dtype=F32)
    decay_i, decay_v = np.asarray(decay_i, F32), np.asarray(decay_v, F32)
    theta = np.broadcast_to(np.asarray(theta, F32), current.shape[1:])
    c = np.zeros(current.shape[1], F32)
    v = np.zeros(current.shape[1], F32)
    spikes = np.zeros(current.shape, dtype=bool)
    equal = np.zeros(len(current), dtype=np.int64)
    over = np.zeros(len(current), dtype=np.int64)
    fused = rule == "strict_fma"
    for step in range(len(current)):
        if fused:
            c = (c.astype(np.float64) * decay_i + current[step]).astype(F32)
            u = (v.astype(np.float64) * decay_v + c).astype(F32)
        else:
            c = (c * decay_i).astype(F32) + current[step]
            u = (v * decay_v).astype(F32) + c
        if rule == "snntorch_subtract":
            carried = (v > theta).astype(F32)
            u = (u - (carried * theta).astype(F32)).astype(F32)
            s = u > theta
            v = (u - ((s.astype(F32) - carried) * theta).astype(F32)).astype(F32)
        else:
            s = u >= theta if rule == "ours" else u > theta  # strict, strict_fma, zero
            if rule == "zero":
                v = np.where(s, F32(0.0), u)
            else:
                v = np.where(s, (u - theta).astype(F32), u)
        equal[step] = int(np.count_nonzero(u == theta))
        over[step] = int(np.count_nonzero(v >= theta))
        spikes[step] = s
    return {"spikes": spikes, "equal": equal, "over": over}


def _map_pathways(params: NetworkParams, change) -> NetworkParams:
    sets = tuple(ParamSet(*(change(t, ps.pathway(t)) for t in TERMS)) for ps in params.param_sets)
    return replace(params, param_sets=sets)


def zoh_pathway(pw: PathwayParams) -> PathwayParams:
    """The pathway an exact-exponential consumer runs from our Euler-mapped graph: decays
    ``exp(−(1 − δ))``; the input gains ``g_i·g_v`` folded into w_in (c is linear in I, so
    ``c' = g_v·c`` runs the voltage unchanged); readout leak ``exp(−(1 − τ))`` with its R = 1."""
    decay_i, gain_i = mapping.zoh_equivalent(pw.decay_i)
    decay_v, gain_v = mapping.zoh_equivalent(pw.decay_v)
    tau, _ = mapping.zoh_equivalent(np.array([pw.tau]))
    return replace(
        pw,
        decay_i=decay_i,
        decay_v=decay_v,
        w_in=(pw.w_in * gain_i * gain_v).astype(F32),
        tau=tau[0],
    )


def zoh_params(params: NetworkParams) -> NetworkParams:
    return _map_pathways(params, lambda _term, pw: zoh_pathway(pw))


def without_iwta(params: NetworkParams) -> NetworkParams:
    """The network a consumer that ignores ``threshold_adaptation`` runs: θ = θ0 always (k = 0), the
    pair-driven input current kept (it is in the w_in matrix)."""

    def change(term: str, pw: PathwayParams) -> PathwayParams:
        if not params.iwta_mask >> TERMS.index(term) & 1:
            return pw
        return replace(pw, thresh_add=np.zeros_like(pw.thresh_add))

    return _map_pathways(params, change)


def compare(reference: np.ndarray, other: np.ndarray) -> dict[str, float]:
    """Correlation and largest absolute difference of two term traces (f64 statistics)."""
    reference = np.asarray(reference, np.float64)
    other = np.asarray(other, np.float64)
    if reference.std() > 0 and other.std() > 0:
        corr = float(np.corrcoef(reference, other)[0, 1])
    else:
        corr = float("nan")
    return {
        "corr": corr,
        "max_abs_diff": float(np.max(np.abs(reference - other))) if len(reference) else 0.0,
        "max_abs_ref": float(np.max(np.abs(reference))) if len(reference) else 0.0,
    }
