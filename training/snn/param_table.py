"""The paper's parameter table: what is trained, how many of each, and the allowed ranges.

The ranges are enforced by the linear exterior penalty (zero inside, linear outside)::

    penalty = Σ_p Σ_elements relu(lo_p − p) + relu(p − hi_p)

Decays, τ ∈ [0, 1]; input and output weights, slopes and the gain in [0, ∞) (the signs live in the pair
layout, ``pathway.py``); thresholds θ0 ≥ 1e-3 and threshold increments k ≥ 1e-6 (strictly positive, so the
counter bound θ0/k stays finite). After each optimiser step the ranges the blob requires (decays and τ in
[0, 1], θ0 and k positive) are also projected onto (``project_hard_ranges``), so an exported model is
always valid; the penalty keeps the optimiser from leaning on the projection.

**Integral saturation tie (a penalty).** Hold an error of magnitude |u| (deg/s) until every counter of
the integral pathway sits at its bound. With x = S·u, pair k's encoder units fire at
``p₊ = clip(α + β|x|, 0, 1)`` and ``p₋ = clip(α − β|x|, 0, 1)``, and both neurons of the pair get the
current w·(e_j + e_q), on average (after the current filter)::

    c̄      = w·(p₊ + p₋) / (1 − δi)                      (= 2α·w/(1 − δi) in the linear range)
    θ_win  = θ0 − k·B,   θ_lose = θ0 + k·B              (0 and 2θ0 with B = θ0/k)
    r(θ)   = clip((c̄ − (1 − δv)·θ/2) / θ, 0, 1)         integrate-and-fire rate, r = 1 for θ ≤ 0
    D_k    = r(θ_win) − r(θ_lose)                        the pair's saturated rate difference
    I_sat  = |g·O| · Σ_k W_out,k · D_k

(the rate of a soft-reset neuron whose voltage ramps from 0 to θ: the leak costs (1 − δv)·θ/2 per
step on average). The losing neuron is not silent at the bound: at the initialisation (α = 0.5, w = 0.4,
θ0 = 1, δi ≈ 0, δv ≈ 0.96) it fires at (c̄ − (1 − δv)·θ0)/2θ0 ≈ 0.18 of the steps, so D ≈ 0.82, not 1
(with the old w = 0.5, δv ≈ 1: 0.25, and a network tied by ΣW_out alone saturated at 0.75×). The level is
computed at ``SATURATING_ERROR_DEG_S`` (the windup experiment's 100 deg/s); it depends on |u| only
through p₊ + p₋, which is 2α wherever the encoder is linear and 1 for every |u| when α = 0.5. Both
polarities (the even or the odd neuron of each pair winning) are evaluated; ``integral_saturation`` is
their mean. The stock PID saturates at ``ki·iLimit`` (500·33.3 = 16 650 for roll and pitch,
16.7·166.7 ≈ 2 784 for yaw). The tie is the penalty ``relu(|I_sat/(ki·iLimit) − 1| − tolerance)`` per
axis and polarity (averaged over the polarities), so the anti-windup limit matches the PID's to within the
tolerance (default 5 %); the authors' network, without it, saturates at about 5× the PID's limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch

from training.snn.params import AXES, TERMS


@dataclass(frozen=True)
class ParamRange:
    name: str
    per: str  # "pair", "neuron" or "set": what one trained value belongs to
    lo: float
    hi: float
    hard: bool  # projected after each step (the blob rejects values outside)
    meaning: str


TABLE = (
    ParamRange("input_scale", "set", -math.inf, math.inf, False, "input scale S (sign convention, f64)"),
    ParamRange("enc_offset", "pair", 0.0, 1.0, False, "encoder offset α"),
    ParamRange("enc_slope", "pair", 0.0, math.inf, False, "encoder slope β (±β on the pair)"),
    ParamRange("w_in", "pair", 0.0, math.inf, False, "input weight (symmetric in a pair)"),
    ParamRange("decay_i", "neuron", 0.0, 1.0, True, "current decay δi"),
    ParamRange("decay_v", "neuron", 0.0, 1.0, True, "voltage decay δv"),
    ParamRange("theta0", "neuron", 1e-3, math.inf, True, "base threshold θ0"),
    ParamRange("thresh_add", "neuron", 1e-6, math.inf, True, "IWTA threshold increment k"),
    ParamRange("w_out", "pair", 0.0, math.inf, False, "output weight (antisymmetric in a pair)"),
    ParamRange("tau", "set", 0.0, 1.0, True, "readout leak τ"),
    ParamRange("gain", "set", 0.0, math.inf, False, "readout gain g"),
)


def _active(model, term: str, entry: ParamRange) -> torch.nn.Parameter | None:
    """The parameter if it is trained in this pathway (k only with IWTA), else None."""
    param = getattr(model.pathways[term], entry.name)
    if not param.requires_grad:
        return None
    return param


def range_penalty(model) -> torch.Tensor:
    """Σ relu(lo − p) + relu(p − hi) over every trained value of every pathway (module docstring)."""
    total = torch.zeros((), dtype=torch.float32, device=model.unit_pathway.device)
    for term in TERMS:
        for entry in TABLE:
            param = _active(model, term, entry)
            if param is None:
                continue
            outside = torch.zeros((), dtype=param.dtype, device=param.device)
            if math.isfinite(entry.lo):
                outside = outside + torch.relu(entry.lo - param).sum()
            if math.isfinite(entry.hi):
                outside = outside + torch.relu(param - entry.hi).sum()
            total = total + outside.float()
    return total


@torch.no_grad()
def project_hard_ranges(model) -> None:
    """Clamp the values the blob requires to be in range (``hard`` rows) into their ranges."""
    for term in TERMS:
        for entry in TABLE:
            if entry.hard:
                param = getattr(model.pathways[term], entry.name)
                param.clamp_(
                    min=entry.lo if math.isfinite(entry.lo) else None,
                    max=entry.hi if math.isfinite(entry.hi) else None,
                )


SATURATING_ERROR_DEG_S = 100.0


def _integrate_and_fire_rate(current: torch.Tensor, theta: torch.Tensor, decay_v: torch.Tensor):
    """r(θ) of the module docstring: mean spikes per step for a mean current ``current``."""
    leak = (1.0 - decay_v) * theta.clamp(min=0.0) / 2.0
    rate = (current - leak) / theta.clamp(min=1e-6)
    return torch.where(theta > 0, rate.clamp(0.0, 1.0), torch.ones_like(rate))


def integral_saturation_levels(model, error_deg_s: float = SATURATING_ERROR_DEG_S) -> torch.Tensor:
    """|I| at the counters' bounds for a held error of ``error_deg_s`` (module docstring), per parameter
    set and polarity [A, 2] (command units): column 0 with the even neurons winning, 1 the odd."""
    path = model.pathways["i"]
    x = (path.input_scale.abs() * error_deg_s).float().unsqueeze(-1)  # [A, 1]
    alpha, beta = path.enc_offset, path.enc_slope  # [A, K]
    pair_rate = (alpha + beta * x).clamp(0.0, 1.0) + (alpha - beta * x).clamp(0.0, 1.0)
    arrays = path.unit_arrays()
    leak_i = (1.0 - arrays["decay_i"]).clamp(min=1e-6)
    current = arrays["w_in"] * pair_rate.repeat_interleave(2, dim=-1) / leak_i  # [A, N]
    swing = arrays["thresh_add"] * arrays["counter_bound"]
    winning = _integrate_and_fire_rate(current, arrays["theta0"] - swing, arrays["decay_v"])
    losing = _integrate_and_fire_rate(current, arrays["theta0"] + swing, arrays["decay_v"])
    even, odd = slice(0, None, 2), slice(1, None, 2)
    differences = torch.stack(
        [winning[..., even] - losing[..., odd], winning[..., odd] - losing[..., even]], dim=-1
    )  # [A, K, 2]
    scale = (path.gain * path.out_scale).abs().unsqueeze(-1)  # [A, 1]
    return scale * (path.w_out.unsqueeze(-1) * differences).sum(dim=-2)


def integral_saturation(model, error_deg_s: float = SATURATING_ERROR_DEG_S) -> torch.Tensor:
    """I_sat of the integral pathway per parameter set [A] (command units): the mean of the two
    polarities of ``integral_saturation_levels``."""
    return integral_saturation_levels(model, error_deg_s).mean(dim=-1)


def pid_integral_limits(model, gains: Mapping[str, object]) -> torch.Tensor:
    """ki·iLimit of the stock PID for each trained axis [A]."""
    return torch.tensor([gains[AXES[a]].ki * gains[AXES[a]].i_limit for a in model.axes], dtype=torch.float32)


def saturation_penalty(model, limits: torch.Tensor, tolerance: float = 0.05) -> torch.Tensor:
    """Σ_axes mean_polarity relu(|I_sat / limit − 1| − tolerance): zero while both polarities'
    saturation levels are within the tolerance of the PID's limit."""
    ratio = integral_saturation_levels(model) / limits.to(model.unit_pathway.device).unsqueeze(-1)
    return torch.relu((ratio - 1.0).abs() - tolerance).mean(dim=-1).sum()


@dataclass(frozen=True)
class CountRow:
    term: str
    name: str
    per: str
    trained: int  # independent trained values (pair-tied values once)
    deployed: int  # values in the blob
    lo: float
    hi: float
    meaning: str


def parameter_counts(model) -> list[CountRow]:
    """One row per (pathway, parameter): trained and deployed counts over all parameter sets."""
    rows = []
    for term in TERMS:
        path = model.pathways[term]
        for entry in TABLE:
            param = getattr(path, entry.name)
            deployed = path.n_sets * (1 if entry.per == "set" else path.n_units)
            rows.append(
                CountRow(
                    term,
                    entry.name,
                    entry.per,
                    param.numel() if param.requires_grad else 0,
                    deployed,
                    entry.lo,
                    entry.hi,
                    entry.meaning,
                )
            )
        rows.append(
            CountRow(term, "out_scale", "set", 0, path.n_sets, -math.inf, math.inf, "output scale O (fixed)")
        )
        bound_meaning = "counter bound B = θ0/k (derived)" if path.iwta else "counter bound (0: no IWTA)"
        rows.append(
            CountRow(
                term, "counter_bound", "neuron", 0, path.n_sets * path.n_units, 0.0, math.inf, bound_meaning
            )
        )
    return rows


def _range_text(lo: float, hi: float) -> str:
    left = "(-inf" if math.isinf(lo) else f"[{lo:g}"
    right = "inf)" if math.isinf(hi) else f"{hi:g}]"
    return f"{left}, {right}"


def format_parameter_table(model) -> str:
    """The table as text (``groundstation train --show-params``)."""
    rows = parameter_counts(model)
    axes = ", ".join(AXES[a] for a in model.axes)
    lines = [
        f"axes: {axes} (one parameter set each); units per axis: "
        + ", ".join(f"{t.upper()} {model.pathways[t].n_units}" for t in TERMS),
        f"{'path':4} {'parameter':13} {'per':6} {'trained':>8} {'deployed':>8}  {'range':16} meaning",
    ]
    for row in rows:
        lines.append(
            f"{row.term.upper():4} {row.name:13} {row.per:6} {row.trained:8d} {row.deployed:8d}  "
            f"{_range_text(row.lo, row.hi):16} {row.meaning}"
        )
    for term in TERMS:
        trained = sum(r.trained for r in rows if r.term == term)
        deployed = sum(r.deployed for r in rows if r.term == term)
        lines.append(f"total {term.upper()}: {trained} trained, {deployed} deployed")
    lines.append(f"total: {sum(r.trained for r in rows)} trained, {sum(r.deployed for r in rows)} deployed")
    return "\n".join(lines)
