"""The training loss: J = w_mse·MSE + w_corr·(1 − ρ) + penalty, penalty = w_pen·range + w_sat·saturation.

Per trained axis a and term p (P, I, D), with the target normalised by a per-term scale σ_ap stored with
the model (the standard deviation of that PID term over the training flights)::

    MSE_ap = mean_{t,b} ((ŷ − y)/σ_ap)²
    ρ_ap   = Σ (ŷ − mean ŷ)(y − mean y) / sqrt(Σ (ŷ − mean ŷ)² · Σ (y − mean y)²)   over time and batch

MSE and 1 − ρ are averaged over the (axis, term) pairs; a term whose target is constant (the yaw D term,
kd = 0) has no correlation and contributes its MSE only. ρ = 1 gives 1 − ρ = 0; ρ = −1 gives 2.
The range and saturation penalties are those of ``training.snn.param_table``.

Optional sum term (weight w_sum > 0, with a per-axis scale σ_a: the std of the target's P + I + D over the
training flights). The torque the rate loop applies is the sum, so the three pathways' errors count
together, where they can cancel or add::

    Σ̂_a = (ŷ_aP + ŷ_aI + ŷ_aD)/σ_a,   Σ_a = (y_aP + y_aI + y_aD)/σ_a
    J  += w_sum·(w_mse·mean_a MSE(Σ̂_a, Σ_a) + w_corr·mean_a (1 − ρ(Σ̂_a, Σ_a)))

The D of the target sum is the D target as trained (band-limited when ``d_target_cutoff_hz`` > 0), so the
sum term asks for the same D as the D term does. Per-term MSE scores each pathway's noise on its own scale;
the sum term scores it on the sum's, the scale ``evaluate``'s ``sum`` figure is judged on.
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
    sum: float = 0.0  # weight of the sum term (module docstring); 0: off


@dataclass(frozen=True)
class LossParts:
    total: torch.Tensor
    mse: torch.Tensor  # [A, 3]
    corr: torch.Tensor  # [A, 3] (1 − ρ), 0 where the target is constant
    penalty: torch.Tensor
    rho: torch.Tensor  # [A, 3], NaN where the target is constant
    sum_rho: torch.Tensor | None = None  # [A] ρ of the sum, when the sum term is on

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
    sum_scale: torch.Tensor | None = None,
) -> LossParts:
    """prediction, target: [T, B, A, 3] command units; scale [A, 3] (> 0); penalty: the weighted scalar
    of ``weighted_penalty``; sum_scale [A] (> 0): needed when ``weights.sum`` > 0."""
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
    sum_rho = None
    if weights.sum > 0:
        if sum_scale is None or sum_scale.shape != scale.shape[:-1]:
            raise ValueError(f"the sum term needs a sum_scale of shape {tuple(scale.shape[:-1])}")
        pred_sum, targ_sum = prediction.sum(dim=-1) / sum_scale, target.sum(dim=-1) / sum_scale
        mse_sum = ((pred_sum - targ_sum) ** 2).mean(dim=(0, 1))
        sum_varying = targ_sum.std(dim=(0, 1)) > 1e-6
        rho_sum = pearson(pred_sum, targ_sum, dims=(0, 1))
        corr_sum = torch.where(sum_varying, 1.0 - rho_sum, torch.zeros_like(rho_sum))
        corr_sum_mean = corr_sum.sum() / sum_varying.sum().clamp(min=1)
        total = total + weights.sum * (weights.mse * mse_sum.mean() + weights.corr * corr_sum_mean)
        sum_rho = rho_sum.detach()
    return LossParts(total, mse.detach(), corr.detach(), penalty.detach(), rho_or_nan, sum_rho)


def weighted_penalty(range_penalty: torch.Tensor, saturation_penalty: torch.Tensor, weights: LossWeights):
    """w_pen·range + w_sat·saturation."""
    return weights.penalty * range_penalty + weights.saturation * saturation_penalty
