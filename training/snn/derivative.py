"""The derivative pathway: a fast and a slow group of pairs whose readouts are subtracted.

Layout of a D pathway with G groups (N = 4G neurons): pairs 0…G−1 are the fast group (neurons 0…2G−1),
pairs G…2G−1 the slow group (neurons 2G…4G−1). Both groups see the same encoded input; they differ only in
their decays, and the slow group's output weights carry the opposite sign::

    wo_2k = +W_k, wo_2k+1 = −W_k          fast pair k
    wo_2k = −W_k, wo_2k+1 = +W_k          slow pair k

Why it differentiates: with δv = 1 and soft reset a neuron fires at the rate of its current, and the current
is a low-pass of the encoder rate r with DC gain w/(1 − δi). Give both groups the same DC gain
(w = (1 − δi)·w0) and the readout is, on average, W·(LP_fast(r) − LP_slow(r)). For a ramp r = a·t a
first-order low-pass lags by δ/(1 − δ) steps, so::

    LP_fast(r) − LP_slow(r) → a·(δs/(1 − δs) − δf/(1 − δf))      a constant proportional to the slope

and for a sine the difference leads the input by up to 90°: a band-pass approximation of d/dt.
The fast pairs relay (δi = 0, w = θ0 = 1: each encoder spike fires its neuron at once); a fast input weight
below θ0 would need two encoder spikes per hidden spike and delay sparse inputs.
"""

from __future__ import annotations

import torch


def derivative_output_signs(n_groups: int) -> torch.Tensor:
    """Per-neuron output signs [4G]: (+, −) for the fast pairs, (−, +) for the slow pairs."""
    fast = torch.tensor([1.0, -1.0]).repeat(n_groups)
    return torch.cat([fast, -fast])


def lag_steps(decay: float) -> float:
    """Steady-state lag of the first-order low-pass c ← δ·c + (1 − δ)·x behind a ramp, in steps."""
    if not 0.0 <= decay < 1.0:
        raise ValueError(f"a low-pass decay must be in [0, 1), got {decay}")
    return decay / (1.0 - decay)


def matched_input_weight(decay_i: float, dc_gain: float = 1.0) -> float:
    """The input weight that gives a group the current DC gain ``dc_gain``: w = (1 − δi)·dc_gain."""
    return (1.0 - decay_i) * dc_gain
