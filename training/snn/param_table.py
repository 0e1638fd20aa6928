"""The paper's parameter table: what is trained, how many of each, and the allowed ranges.

The ranges are enforced by the linear exterior penalty (zero inside, linear outside)::

    penalty = Σ_p Σ_elements relu(lo_p − p) + relu(p − hi_p)

Decays, τ ∈ [0, 1]; input and output weights, slopes and the gain in [0, ∞) (the signs live in the pair
layout, ``pathway.py``); thresholds θ0 ≥ 1e-3 and threshold increments k ≥ 1e-6 (strictly positive, so the
counter bound θ0/k stays finite). After each optimiser step the ranges the blob requires (decays and τ in
[0, 1], θ0 and k positive) are also projected onto (``project_hard_ranges``), so an exported model is
always valid; the penalty keeps the optimiser from leaning on the projection.

**Integral saturation tie (a penalty).** When the positive neurons of the integral pathway fire every step
and the negative ones never do, acc = ΣW_out and the readout settles at
``I_sat = |g·O|·Σ_k W_out,k``. The stock PID saturates at ``ki·iLimit`` (500·33.3 = 16 650 for roll and
pitch, 16.7·166.7 ≈ 2 784 for yaw). The tie is the penalty
``relu(|I_sat/(ki·iLimit) − 1| − tolerance)`` per axis, so the anti-windup limit matches the PID's to within
the tolerance (default 5 %); the authors' network, without it, saturates at about 5× the PID's limit.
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


def integral_saturation(model) -> torch.Tensor:
    """I_sat = |g·O|·Σ_k W_out,k of the integral pathway, per parameter set [A] (command units)."""
    path = model.pathways["i"]
    return (path.gain * path.out_scale).abs() * path.w_out.sum(dim=-1)


def pid_integral_limits(model, gains: Mapping[str, object]) -> torch.Tensor:
    """ki·iLimit of the stock PID for each trained axis [A]."""
    return torch.tensor([gains[AXES[a]].ki * gains[AXES[a]].i_limit for a in model.axes], dtype=torch.float32)


def saturation_penalty(model, limits: torch.Tensor, tolerance: float = 0.05) -> torch.Tensor:
    """Σ_axes relu(|I_sat / limit − 1| − tolerance): zero while the saturation is within the tolerance."""
    ratio = integral_saturation(model) / limits.to(model.unit_pathway.device)
    return torch.relu((ratio - 1.0).abs() - tolerance).sum()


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
