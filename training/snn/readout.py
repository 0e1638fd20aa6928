"""Leaky-integrator readout: one output per pathway, the controller's P, I or D term.

Per step (``docs/network.md`` step 4)::

    acc  = Σ_j wo_j·s_j                 weighted sum of the hidden spikes (signed output weights)
    y   ← τ·y + (1 − τ)·acc             leaky integrator, τ ∈ [0, 1]: a first-order low-pass of acc
    term = (y·g)·O                      gain g (trained) and output scale O (fixed, command units)

``acc`` has no state, so it is computed for a whole window with one matrix product; only ``y`` is a
recurrence, stepped over the tiny [batch, axes, pathways] tensor.
"""

from __future__ import annotations

import torch


def readout_step(y: torch.Tensor, acc: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
    """y ← τ·y + (1 − τ)·acc."""
    return y * tau + acc * (1.0 - tau)


def leaky_readout(
    acc: torch.Tensor, y0: torch.Tensor, tau: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Run ``readout_step`` over time: acc [T, ...], y0 [...]; returns (y for every step [T, ...], last y)."""
    y = y0
    outputs = []
    for acc_t in acc.unbind(0):
        y = readout_step(y, acc_t, tau)
        outputs.append(y)
    return torch.stack(outputs), y


def scale_output(y: torch.Tensor, gain: torch.Tensor, out_scale: torch.Tensor) -> torch.Tensor:
    """term = (y·g)·O."""
    return y * gain * out_scale
