"""Input scaling and the stochastic population encoder (``docs/network.md`` steps 0 and 1).

Per pathway, from the axis' rate setpoint r and measured rate m (f32, deg/s)::

    u = f32(r − m)   (input kind "error")        u = m   (input kind "measurement")
    x = f32(f64(u) · S)                          S: the pathway's f64 input scale (it carries the sign)

Per encoder unit j, with one uniform draw U_j ∈ [0, 1]::

    tuned_j = f32(f32(b_j · x) + a_j)            b_j the signed slope, a_j the offset
    e_j     = 1 if tuned_j > U_j else 0          (strict)

so P(e_j = 1) = clip(b_j · x + a_j, 0, 1). Every function is element-wise and broadcasts, so the same code
serves one step or a whole block of steps.
"""

from __future__ import annotations

import numpy as np

from training.snn.params import InputKind

F32 = np.float32


def pathway_input(setpoint: np.ndarray, measured: np.ndarray, kind: InputKind) -> np.ndarray:
    """``u``: the error f32(r − m) or the measurement m (f32 arrays of any matching shape)."""
    measured = np.asarray(measured, dtype=F32)
    if kind == InputKind.MEASUREMENT:
        return measured
    return np.asarray(setpoint, dtype=F32) - measured


def scale_input(u: np.ndarray, input_scale: float) -> np.ndarray:
    """``x = f32(f64(u) · S)``: widened to f64, one f64 product, rounded to f32 once."""
    return (np.asarray(u, dtype=F32).astype(np.float64) * float(input_scale)).astype(F32)


def tuning(x: np.ndarray, slope: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``tuned = f32(f32(b · x) + a)`` (two f32 roundings, no fused multiply-add)."""
    return (slope * x).astype(F32) + offset


def encode(x: np.ndarray, slope: np.ndarray, offset: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """Encoder spikes (bool): ``tuned > U``."""
    return tuning(x, slope, offset) > uniforms
