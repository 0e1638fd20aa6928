"""Discrete step ↔ NIR continuous-time parameters (``docs/nir.md``, "The mapping").

Our network advances in steps of ``dt`` (2 ms at 500 Hz) with per-step decays; NIR's neurons are ODEs that
a consumer discretises at its own step. The export uses the forward-Euler correspondence, the one the
common NIR importers (snnTorch, SpikingJelly, Spyx, Norse) discretise with::

    τ dx/dt = −x + R·u   --Euler, step dt-->   x ← (1 − dt/τ)·x + (dt/τ)·R·u

so a decay δ and a unit input gain map to::

    τ = dt / (1 − δ)            δ = 1 − dt/τ
    R = τ / dt  (= 1/(1 − δ))   gain (dt/τ)·R = 1

CUBA-LIF (current first, then the voltage with the new current)::

    τ_syn = dt/(1 − δi),  w_in = τ_syn/dt   ⇒  c ← δi·c + W·e
    τ_mem = dt/(1 − δv),  r    = τ_mem/dt   ⇒  v ← δv·v + c

Leaky-integrator readout ``y ← τr·y + (1 − τr)·acc``: ``τ_LI = dt/(1 − τr)`` with ``R = 1``.

A consumer that integrates exactly (exponential / zero-order hold, e.g. Rockpool) computes instead
``δ' = exp(−dt/τ) = exp(−(1 − δ))`` and an input gain ``(1 − δ')·R = (1 − δ')/(1 − δ)``;
``zoh_equivalent`` gives those values so their cost can be measured with the reference inference.

δ = 1 (no leak: the default model's D membranes) has no finite τ; it is written as ``τ = 2²⁶·dt``
(``NO_LEAK_TAU_STEPS``), the smallest τ whose Euler decay ``1 − 2⁻²⁶`` and exponential decay
``exp(−2⁻²⁶)`` both round to exactly 1 in f32, with the finite gain R = 2²⁶ (τ = ∞ would make the Euler
gain 0·∞). δ = 0 maps to τ = dt and R = 1.

All continuous values are f64; ``decay_from_tau`` rounds once to f32 and gives back the exported decay's
exact bits (the f64 round trip errs by a few f64 ulps, far below half an f32 ulp).
"""

from __future__ import annotations

import numpy as np

F32 = np.float32
DT_S = 0.002  # the rate loop's step: 500 Hz
NO_LEAK_TAU_STEPS = 2.0**26  # τ/dt written for a decay of exactly 1


def tau_from_decay(decay, dt: float = DT_S) -> np.ndarray:
    """``τ = dt / (1 − δ)`` in f64 (``2²⁶·dt`` for δ = 1)."""
    decay = np.asarray(decay, dtype=np.float64)
    leaky = decay < 1.0
    return np.where(leaky, dt / np.where(leaky, 1.0 - decay, 1.0), NO_LEAK_TAU_STEPS * dt)


def unit_gain(tau, dt: float = DT_S) -> np.ndarray:
    """``R = τ / dt``: the resistance (or w_in) that makes the Euler input gain (dt/τ)·R exactly 1."""
    return np.asarray(tau, dtype=np.float64) / dt


def decay_from_tau(tau, dt: float = DT_S) -> np.ndarray:
    """``δ = f32(1 − dt/τ)`` (``τ = 2²⁶·dt`` gives exactly 1, as does τ = ∞)."""
    tau = np.asarray(tau, dtype=np.float64)
    return (1.0 - dt / tau).astype(F32)


def euler_gain(tau, resistance, dt: float = DT_S) -> np.ndarray:
    """``(dt/τ)·R``: the input gain a forward-Euler consumer applies (1 for our own exports)."""
    return dt / np.asarray(tau, dtype=np.float64) * np.asarray(resistance, dtype=np.float64)


def zoh_equivalent(decay) -> tuple[np.ndarray, np.ndarray]:
    """What an exact-exponential consumer makes of an exported decay δ: ``(δ', gain)`` with
    ``δ' = exp(−(1 − δ))`` and ``gain = (1 − δ')/(1 − δ)`` (1 where δ = 1), both f32."""
    decay = np.asarray(decay, dtype=np.float64)
    zoh = np.exp(-(1.0 - decay))
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.where(decay < 1.0, (1.0 - zoh) / (1.0 - decay), 1.0)
    return zoh.astype(F32), gain.astype(F32)
