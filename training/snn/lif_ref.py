"""The current-based leaky integrate-and-fire neuron (CUBA-LIF), ``docs/network.md`` step 3.

Per neuron, current first, then the voltage with the *new* current, then the spike and soft reset::

    c ← f32(f32(c · δi) + I)
    v ← f32(f32(v · δv) + c)
    s = 1 if v ≥ θ else 0        (non-strict)
    v ← f32(v − θ) where s = 1   (reset by subtraction; no refractory period, resting potential 0)
"""

from __future__ import annotations

import numpy as np

F32 = np.float32


def lif_step(
    current: np.ndarray,
    voltage: np.ndarray,
    input_current: np.ndarray,
    decay_i: np.ndarray,
    decay_v: np.ndarray,
    theta: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One update -> (new current, new voltage after the reset, spikes as bool)."""
    current = (current * decay_i).astype(F32) + input_current
    voltage = (voltage * decay_v).astype(F32) + current
    spikes = voltage >= theta
    voltage = np.where(spikes, (voltage - theta).astype(F32), voltage)
    return current, voltage, spikes
