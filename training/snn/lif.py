"""Current-based leaky integrate-and-fire neurons (CUBA-LIF) with soft reset.

Per neuron and step, in this order (``docs/network.md`` step 3: current first, then the voltage with the
new current)::

    c ← δi·c + I                      synaptic current, decay δi ∈ [0, 1]
    v ← δv·v + c                      membrane voltage, decay δv ∈ [0, 1], resting potential 0
    s = H(v − θ)                      spike when v >= θ (arctan surrogate in the backward pass)
    v ← v − s·θ                       soft reset: subtract the threshold, keep the excess

Choice: the reset is detached by default (``detach_reset=True``): the gradient does not flow through the
``s`` of the reset term, only through θ. Without it, each spike's surrogate gradient feeds back into the
voltage it just reset, which makes the backward pass through long windows noisy (Zenke & Vogels 2021 found
detaching harmless or helpful). θ still gets gradient through the reset, which IWTA needs.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from training.snn.surrogate import spike_fn


class LifState(NamedTuple):
    current: torch.Tensor
    voltage: torch.Tensor

    @staticmethod
    def zeros(shape, device=None, dtype=torch.float32) -> LifState:
        return LifState(
            torch.zeros(shape, device=device, dtype=dtype), torch.zeros(shape, device=device, dtype=dtype)
        )

    def detach(self) -> LifState:
        return LifState(self.current.detach(), self.voltage.detach())


def lif_step(
    state: LifState,
    input_current: torch.Tensor,
    decay_i: torch.Tensor,
    decay_v: torch.Tensor,
    theta: torch.Tensor,
    alpha: float = 2.0,
    detach_reset: bool = True,
) -> tuple[torch.Tensor, LifState]:
    """One step (module docstring). Returns (spikes, new state); all tensors broadcast together."""
    current = state.current * decay_i + input_current
    voltage = state.voltage * decay_v + current
    spikes = spike_fn(voltage - theta, alpha)
    reset = spikes.detach() if detach_reset else spikes
    return spikes, LifState(current, voltage - reset * theta)
