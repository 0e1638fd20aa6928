"""Heaviside spikes with the arctan surrogate gradient.

Forward (the spike)::

    spike(u) = H(u) = 1 if u >= 0 else 0           u = v - θ: a neuron spikes when v >= θ

Backward (the derivative of the smooth stand-in S(u) = (1/π)·arctan(π/2·α·u) + 1/2)::

    dS/du = (α/2) / (1 + (π/2·α·u)²)

This is the "ATan" surrogate of Fang et al. (2021) as SpikingJelly (``surrogate.ATan``) and snnTorch
(``surrogate.atan``) define it; both use the same backward formula. They differ at u = 0 exactly: snnTorch
spikes only for u > 0, SpikingJelly and this module for u >= 0 (the deck's ``v >= θ``). α sets the width:
the peak gradient is α/2 at u = 0, and it halves at |u| = 2/(π·α).
"""

from __future__ import annotations

import math

import torch


class _ArctanSpike(torch.autograd.Function):
    @staticmethod
    def forward(ctx, u: torch.Tensor, alpha: float) -> torch.Tensor:
        ctx.save_for_backward(u)
        ctx.alpha = alpha
        return (u >= 0).to(u.dtype)

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor):
        (u,) = ctx.saved_tensors
        alpha = ctx.alpha
        slope = (alpha / 2.0) / (1.0 + (math.pi / 2.0 * alpha * u) ** 2)
        return grad_output * slope, None


def spike_fn(u: torch.Tensor, alpha: float = 2.0) -> torch.Tensor:
    """H(u) forward, arctan surrogate backward (module docstring). ``alpha`` must be positive."""
    if not alpha > 0:
        raise ValueError(f"surrogate alpha must be positive, got {alpha}")
    return _ArctanSpike.apply(u, float(alpha))


def smooth_spike(u: torch.Tensor, alpha: float = 2.0) -> torch.Tensor:
    """S(u) = (1/π)·arctan(π/2·α·u) + 1/2: the function whose derivative is the surrogate gradient."""
    return torch.atan(math.pi / 2.0 * alpha * u) / math.pi + 0.5
