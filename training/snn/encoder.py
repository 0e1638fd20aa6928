"""Stochastic rate encoder: each unit spikes with probability clip(b·x + a, 0, 1).

Per unit j and step (``docs/network.md`` step 1)::

    tuned_j = b_j·x + a_j                          b_j = +β_k for the even unit of pair k, −β_k for the odd
    e_j     = 1 if tuned_j > U_j else 0            U_j ~ Uniform[0, 1), one draw per unit per step

For training the spike is written e = 1 − H(U − tuned) with H the Heaviside of ``surrogate.spike_fn``, so
it is exactly the strict comparison of the deck and its backward pass is the arctan surrogate of
(tuned − U): the offsets a, the slopes b and whatever produced x (the input scale) get gradients.

The encoder has no state, so it runs on a whole window at once (time is just another batch axis).
"""

from __future__ import annotations

import torch

from training.snn.surrogate import spike_fn


def pair_signs(n_units: int, device=None) -> torch.Tensor:
    """[+1, −1, +1, −1, ...]: the sign of the tuning slope of each unit of a pair layout."""
    if n_units % 2:
        raise ValueError(f"a pair layout needs an even number of units, got {n_units}")
    return torch.tensor([1.0, -1.0], device=device).repeat(n_units // 2)


def expand_pairs(per_pair: torch.Tensor) -> torch.Tensor:
    """[..., K] -> [..., 2K]: both units of pair k get value k."""
    return per_pair.repeat_interleave(2, dim=-1)


def pair_partner(values: torch.Tensor) -> torch.Tensor:
    """[..., 2K] -> [..., 2K] with each pair's two entries swapped (the partner q of unit j)."""
    shape = values.shape
    return values.reshape(*shape[:-1], shape[-1] // 2, 2).flip(-1).reshape(shape)


def encode(
    x: torch.Tensor, offset: torch.Tensor, slope: torch.Tensor, uniforms: torch.Tensor, alpha: float
) -> torch.Tensor:
    """Encoder spikes for inputs ``x`` [..., N] (already broadcast per unit), per-unit ``offset`` and signed
    ``slope`` [N] (or broadcastable) and ``uniforms`` of x's shape; returns float spikes of that shape."""
    tuned = slope * x + offset
    return 1.0 - spike_fn(uniforms - tuned, alpha)
