"""Input-weighted threshold adaptation (IWTA), the integral pathway's memory.

Both encoder units of a pair (j and its partner q) drive both neurons of the pair, and each neuron's
threshold moves with the *difference* of the two encoder spikes (``docs/network.md`` step 2)::

    I_j = e_j·w_j + e_q·w_j                         input current (w_j equal within a pair)
    t_j ← clamp(t_j − e_j + e_q, −B_j, B_j)          threshold counter, an integral of the encoded input
    θ_j = θ0_j + k_j·t_j                             with B_j = θ0_j / k_j, θ_j stays in [0, 2·θ0_j]

A positive input makes the even unit fire more than the odd one, so the even neuron's counter falls and
its threshold drops (it fires more) while the odd neuron's rises: the firing-rate difference of the pair
grows with the integral of the input, and saturates when the counter reaches its bound (anti-windup).
The counter is stepped in the time loop; its increment e_q − e_j has no state and is computed for a whole
window at once.
"""

from __future__ import annotations

import torch

from training.snn.encoder import pair_partner


def iwta_current_and_drift(encoded: torch.Tensor, w_in: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Encoder spikes [..., N] and per-unit input weights -> (input current, counter increment e_q − e_j)."""
    partner = pair_partner(encoded)
    return (encoded + partner) * w_in, partner - encoded


def counter_step(counter: torch.Tensor, drift: torch.Tensor, bound: torch.Tensor) -> torch.Tensor:
    """t ← clamp(t + (e_q − e_j), −B, B); the lower clamp first, as on the deck (same result for B >= 0)."""
    return torch.minimum(torch.maximum(counter + drift, -bound), bound)


def adapted_threshold(theta0: torch.Tensor, thresh_add: torch.Tensor, counter: torch.Tensor) -> torch.Tensor:
    """θ = θ0 + k·t."""
    return theta0 + thresh_add * counter


def counter_bound(theta0: torch.Tensor, thresh_add: torch.Tensor) -> torch.Tensor:
    """B = θ0 / k, so that θ spans exactly [0, 2·θ0]; 0 where k is 0 (no adaptation)."""
    safe = torch.where(thresh_add > 0, thresh_add, torch.ones_like(thresh_add))
    return torch.where(thresh_add > 0, theta0 / safe, torch.zeros_like(theta0))
