"""The training loss: J = w_mse·MSE + w_corr·(1 − ρ) + penalty, penalty = w_pen·range + w_sat·saturation.

Per trained axis a and term p (P, I, D), with the target normalised by a per-term scale σ_ap stored with
the model (the standard deviation of that PID term over the training flights)::

    MSE_ap = mean_{t,b} ((ŷ − y)/σ_ap)²
    ρ_ap   = Σ (ŷ − mean ŷ)(y − mean y) / sqrt(Σ (ŷ − mean ŷ)² · Σ (y − mean y)²)   over time and batch

MSE and 1 − ρ are averaged over the (axis, term) pairs; a term whose target is constant (the yaw D term,
kd = 0) has no correlation and contributes its MSE only. ρ = 1 gives 1 − ρ = 0; ρ = −1 gives 2.
The range and saturation penalties are those of ``training.snn.param_table``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

EPS = 1e-8


@dataclass(frozen=True)
class LossWeights:
    mse: float = 1.0
    corr: float = 1.0
    penalty: float = 1.0
    saturation: float = 1.0


@dataclass(frozen=True)
class LossParts:
    total: torch.Tensor
    mse: torch.Tensor  # [A, 3]
    corr: torch.Tensor  # [A, 3] (1 − ρ), 0 where the target is constant
    penalty: torch.Tensor
    rho: torch.Tensor  # [A, 3], NaN where the target is constant

    def as_floats(self) -> dict[str, float]:
        return {
            "loss": float(self.total.detach()),
            "mse": float(self.mse.mean()),
            "one_minus_rho": float(self.corr.mean()),
            "penalty": float(self.penalty),
        }


def pearson(prediction: torch.Tensor, target: torch.Tensor, dims: tuple[int, ...]) -> torch.Tensor:
    """Pearson ρ over ``dims`` (EPS keeps a constant series from dividing by zero: ρ → 0)."""
    pred = prediction - prediction.mean(dim=dims, keepdim=True)
    targ = target - target.mean(dim=dims, keepdim=True)
    numerator = (pred * targ).sum(dim=dims)
    denominator = torch.sqrt((pred * pred).sum(dim=dims) * (targ * targ).sum(dim=dims) + EPS)
    return numerator / denominator


def control_loss(
    prediction: torch.Tensor,
    target: torch.Tensor,
    scale: torch.Tensor,
    penalty: torch.Tensor,
    weights: LossWeights = LossWeights(),
) -> LossParts:
    """prediction, target: [T, B, A, 3] command units; scale [A, 3] (> 0); penalty: the weighted scalar
    of ``weighted_penalty``."""
    if prediction.shape != target.shape or prediction.shape[-2:] != scale.shape:
        raise ValueError(
            f"prediction {tuple(prediction.shape)}, target {tuple(target.shape)} and "
            f"scale {tuple(scale.shape)} do not match"
        )
    pred_n, targ_n = prediction / scale, target / scale
    mse = ((pred_n - targ_n) ** 2).mean(dim=(0, 1))
    varying = targ_n.std(dim=(0, 1)) > 1e-6
    rho = pearson(pred_n, targ_n, dims=(0, 1))
    corr = torch.where(varying, 1.0 - rho, torch.zeros_like(rho))
    n_corr = varying.sum().clamp(min=1)
    total = weights.mse * mse.mean() + weights.corr * corr.sum() / n_corr + penalty
    rho_or_nan = torch.where(varying, rho, torch.full_like(rho, float("nan"))).detach()
    return LossParts(total, mse.detach(), corr.detach(), penalty.detach(), rho_or_nan)


def weighted_penalty(range_penalty: torch.Tensor, saturation_penalty: torch.Tensor, weights: LossWeights):
    """w_pen·range + w_sat·saturation."""
    return weights.penalty * range_penalty + weights.saturation * saturation_penalty
