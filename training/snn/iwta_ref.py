"""Input-weighted threshold adaptation (IWTA), the integral pathway's mechanism (``docs/network.md`` step 2).

Units form pairs (2k, 2k+1); q is j's partner. Each neuron is driven by both encoder units of its pair,
through its own weight, and its threshold counter moves with the *difference* of the pair's spikes::

    I_j = f32(f32(e_j · w_j) + f32(e_q · w_j))
    t_j ← f32(f32(t_j − e_j) + e_q);   if t_j < −B_j: t_j = −B_j;   then if t_j > B_j: t_j = B_j
    θ_j = f32(θ0_j + f32(k_j · t_j))                   (after every counter has moved)

With B_j = θ0_j / k_j the threshold stays in [0, 2·θ0_j]: a neuron whose own unit fires more than its
partner lowers its threshold (it integrates), the partner raises its own. Pathways without IWTA use
``I_j = w_j if e_j else 0`` and ``θ_j = θ0_j``.
"""

from __future__ import annotations

import numpy as np

F32 = np.float32


def partner_index(n_units: int) -> np.ndarray:
    """q for every j: j+1 for even j, j−1 for odd j."""
    return np.arange(n_units) ^ 1


def plain_current(enc: np.ndarray, w_in: np.ndarray) -> np.ndarray:
    """P and D: ``I_j = w_j`` if the unit spiked, else +0."""
    return np.where(enc, w_in, F32(0.0)).astype(F32)


def iwta_current(enc: np.ndarray, enc_partner: np.ndarray, w_in: np.ndarray) -> np.ndarray:
    """``I_j = f32(f32(e_j · w_j) + f32(e_q · w_j))`` (spikes as f32 0/1)."""
    return (enc.astype(F32) * w_in).astype(F32) + (enc_partner.astype(F32) * w_in).astype(F32)


def counter_step(
    counter: np.ndarray, enc: np.ndarray, enc_partner: np.ndarray, bound: np.ndarray
) -> np.ndarray:
    """``t ← clamp(f32(f32(t − e_j) + e_q))``: lower clamp first, then upper, as the spec orders them."""
    moved = (counter - enc.astype(F32)).astype(F32) + enc_partner.astype(F32)
    moved = np.where(moved < -bound, -bound, moved)
    return np.where(moved > bound, bound, moved).astype(F32)


def threshold(theta0: np.ndarray, thresh_add: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """``θ = f32(θ0 + f32(k · t))``."""
    return theta0 + (thresh_add * counter).astype(F32)
