"""The leaky-integrator readout of a pathway and its output scaling (``docs/network.md`` step 4)::

    acc = 0;  for j = 0…N−1:  acc ← f32(acc + f32(wo_j · s_j))     strictly sequential
    y   ← f32(f32(y · τ) + f32(acc · f32(1 − τ)))
    term = f32(f32(y · g) · O)

The sum is an ``np.add.accumulate`` (each partial sum rounded to f32 in order), never ``np.sum`` (pairwise).
Starting from acc = +0 matters only for the sign of an all-zero sum: ``+ 0`` afterwards turns the −0 that
accumulate gives for all-(−0) terms into the +0 the sequential loop gives, and changes nothing else.
"""

from __future__ import annotations

import numpy as np

F32 = np.float32


def readout_sum(w_out: np.ndarray, spikes: np.ndarray) -> np.ndarray:
    """``acc`` over the last axis (spikes bool or f32 0/1, any leading shape)."""
    products = (w_out * spikes.astype(F32)).astype(F32)
    return np.add.accumulate(products, axis=-1, dtype=F32)[..., -1] + F32(0.0)


def one_minus_tau(tau: np.ndarray) -> np.ndarray:
    return (F32(1.0) - np.asarray(tau, dtype=F32)).astype(F32)


def leaky_step(y: np.ndarray, acc: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``y ← f32(f32(y · τ) + f32(acc · f32(1 − τ)))``."""
    return (y * tau).astype(F32) + (acc * one_minus_tau(tau)).astype(F32)


def output_term(y: np.ndarray, gain: np.ndarray, out_scale: np.ndarray) -> np.ndarray:
    """``term = f32(f32(y · g) · O)``."""
    return ((y * gain).astype(F32) * out_scale).astype(F32)
