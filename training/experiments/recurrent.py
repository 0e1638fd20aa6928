"""A self-recurrent integral group: the integrator of earlier work, for comparison with IWTA.

A population of N = 2P CUBA-LIF neurons (P pairs) with the project's encoder and readout, whose spikes
feed back into the population through a fully recurrent, trained weight matrix R [N, N] (one step late,
since a spike is known only after the voltage update). Per step::

    x    = S·u                                       input scaling (u: the error, network units)
    e_j  = 1[b_j·x + a_j > U_j]                      encoder (training/snn/encoder.py), b = ±β per pair
    I_j  = w_j·e_j + Σ_k R_jk·s_k(t−1)               input plus recurrence
    c, v, s = CUBA-LIF(I, θ0)                        training/snn/lif.py (soft reset)
    term = (LI(Σ wo·s)·g)·O                          training/snn/readout.py, wo = ±W per pair

Initialisation (mean field; with δv = 1 and soft reset a neuron fires at the rate c/θ0 while
0 ≤ c ≤ θ0). R starts as a population integrator: R_jk = (ρ/P)·σ_j·σ_k with σ = +1 for the even neuron of a
pair and −1 for the odd one. Then the pair difference d = c₊ − c₋ and the common mode follow::

    d ← (δi + 2ρ)·d + 2wβ·x          λ = δi + 2ρ is the loop gain: λ = 1 integrates, λ < 1 leaks
    c₊ + c₋ → 2αw/(1 − δi)           set to θ0 (both neurons at half rate at rest): w = (1 − δi)/(2α)·θ0

d spans [−θ0, θ0]; its full range is tied to the PID's iLimit (2wβ|S|·rate·iLimit = 1) and the output
weights to ki·iLimit exactly as ``init_from_pid`` ties the IWTA pathway, so both integrators start with the
same gain and the same saturation. ``loop_gain`` λ sets ρ = (λ − δi)/2; training moves R freely.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from training.snn.encoder import encode, expand_pairs, pair_signs
from training.snn.lif import LifState, lif_step
from training.snn.readout import leaky_readout, scale_output


class RecurrentState(NamedTuple):
    current: torch.Tensor  # [B, N]
    voltage: torch.Tensor  # [B, N]
    spikes: torch.Tensor  # [B, N], the last step's (they drive the recurrence)
    readout: torch.Tensor  # [B]


class RecurrentIntegrator(nn.Module):
    """The recurrent integral group (module docstring) for one axis; ``n_pairs`` pairs."""

    def __init__(self, n_pairs: int, surrogate_alpha: float = 2.0, out_scale: float = -10000.0) -> None:
        super().__init__()
        if n_pairs < 1:
            raise ValueError(f"the recurrent group needs at least one pair, got {n_pairs}")
        n = 2 * n_pairs
        self.n_pairs = n_pairs
        self.surrogate_alpha = float(surrogate_alpha)
        self.input_scale = nn.Parameter(torch.tensor(-0.005))
        self.enc_offset = nn.Parameter(torch.full((n_pairs,), 0.5))
        self.enc_slope = nn.Parameter(torch.full((n_pairs,), 0.7))
        self.w_in = nn.Parameter(torch.full((n_pairs,), 0.01))
        self.recurrent = nn.Parameter(torch.zeros(n, n))
        self.decay_i = nn.Parameter(torch.full((n,), 0.99))
        self.decay_v = nn.Parameter(torch.ones(n))
        self.w_out = nn.Parameter(torch.full((n_pairs,), 0.01))
        self.tau = nn.Parameter(torch.tensor(0.98))
        self.gain = nn.Parameter(torch.tensor(1.0))
        self.register_buffer("theta0", torch.ones(n))
        self.register_buffer("out_scale", torch.tensor(float(out_scale)))
        self.register_buffer("signs", pair_signs(n))

    def initial_state(self, batch: int) -> RecurrentState:
        zeros = torch.zeros(batch, 2 * self.n_pairs)
        return RecurrentState(zeros, zeros.clone(), zeros.clone(), torch.zeros(batch))

    def forward(
        self,
        error: torch.Tensor,
        state: RecurrentState | None = None,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, RecurrentState]:
        """error [T, B] (network units) -> I term [T, B] (command units) and the state after the last step."""
        if error.ndim != 2:
            raise ValueError(f"error must be [T, B], got {tuple(error.shape)}")
        state = self.initial_state(error.shape[1]) if state is None else state
        x = (error * self.input_scale).unsqueeze(-1)  # [T, B, 1]
        slope = expand_pairs(self.enc_slope) * self.signs
        uniforms = torch.rand((*error.shape, 2 * self.n_pairs), generator=generator)
        encoded = encode(x, expand_pairs(self.enc_offset), slope, uniforms, self.surrogate_alpha)
        drive = encoded * expand_pairs(self.w_in)
        lif, spikes_prev = LifState(state.current, state.voltage), state.spikes
        spikes = []
        for drive_t in drive.unbind(0):
            current_in = drive_t + spikes_prev @ self.recurrent.T
            spikes_prev, lif = lif_step(
                lif, current_in, self.decay_i, self.decay_v, self.theta0, self.surrogate_alpha, True
            )
            spikes.append(spikes_prev)
        acc = torch.stack(spikes) @ (expand_pairs(self.w_out) * self.signs)  # [T, B]
        y, last_y = leaky_readout(acc, state.readout, self.tau)
        term = scale_output(y, self.gain, self.out_scale)
        return term, RecurrentState(lif.current, lif.voltage, spikes_prev, last_y)


def init_recurrent_from_pid(
    group: RecurrentIntegrator,
    ki: float,
    i_limit: float,
    rate_hz: float,
    loop_gain: float = 1.0,
    seed: int = 0,
    jitter: float = 0.02,
) -> None:
    """Mean-field initialisation (module docstring): integrator of loop gain ``loop_gain``, range tied to
    ``i_limit`` and saturation to ``ki·i_limit`` (network units, like ``init_from_pid``)."""
    if not 0.0 < loop_gain <= 1.5:
        raise ValueError(f"loop_gain must be in (0, 1.5], got {loop_gain}")
    alpha, beta, scale = 0.5, 0.7, -0.005
    n = 2 * group.n_pairs
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        w = 1.0 / (2.0 * beta * abs(scale) * rate_hz * i_limit)
        decay = 1.0 - 2.0 * alpha * w  # common mode at θ0 = 1: w = (1 − δi)/(2α)
        rho = (loop_gain - decay) / 2.0
        group.input_scale.fill_(scale)
        group.enc_offset.fill_(alpha)
        group.enc_slope.fill_(beta)
        group.w_in.fill_(w)
        group.decay_i.copy_(torch.full((n,), decay) - torch.rand(n, generator=generator) * jitter * w)
        group.decay_v.fill_(1.0)
        group.recurrent.copy_(torch.outer(group.signs, group.signs) * rho / group.n_pairs)
        group.w_out.fill_(ki * i_limit / abs(float(group.out_scale)) / group.n_pairs)
        group.tau.fill_(0.98)
        group.gain.fill_(1.0)
