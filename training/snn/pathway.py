"""One pathway's trainable parameters, tied to its pair layout, for one or more parameter sets.

The trained quantities are per pair where the layout ties them and per neuron where it does not. Their
expansion to the deployed per-unit arrays of ``PathwayParams`` (``docs/network.md``) is::

    enc_offset_j = α_k,  enc_slope_2k = +β_k,  enc_slope_2k+1 = −β_k           (k = j div 2)
    w_in_j       = W_in,k                      input weights symmetric within a pair
    w_out_2k     = +σ_k·W_out,k,  w_out_2k+1 = −σ_k·W_out,k    output weights antisymmetric, σ_k = −1 only
                                                               for the slow pairs of a derivative pathway
    decay_i_j, decay_v_j, θ0_j, k_j            per neuron;   B_j = θ0_j / k_j (0 without IWTA)
    input_scale S, τ, g                        per parameter set;  O fixed (not trained)

All tensors have a leading parameter-set dimension A. ``input_scale`` is float64, as in the blob; the rest
is float32.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from training.snn.derivative import derivative_output_signs
from training.snn.encoder import expand_pairs, pair_signs
from training.snn.iwta import counter_bound
from training.snn.params import PathwayParams

PER_PAIR = ("enc_offset", "enc_slope", "w_in", "w_out")
PER_NEURON = ("decay_i", "decay_v", "theta0", "thresh_add")
PER_SET = ("input_scale", "tau", "gain")


class Pathway(nn.Module):
    """Parameters of one pathway (P, I or D) for ``n_sets`` parameter sets; ``n_pairs`` pairs each."""

    def __init__(
        self,
        n_pairs: int,
        n_sets: int,
        iwta: bool,
        derivative_groups: int = 0,
        train_thresholds: bool = False,
    ) -> None:
        super().__init__()
        if n_pairs < 1 or n_sets < 1:
            raise ValueError(f"a pathway needs at least one pair and one set, got {n_pairs} and {n_sets}")
        if derivative_groups and 2 * derivative_groups != n_pairs:
            raise ValueError("a derivative pathway has two pairs (fast and slow) per group")
        self.n_pairs, self.n_sets, self.iwta = n_pairs, n_sets, iwta
        n = 2 * n_pairs
        for name in PER_PAIR:
            self.register_parameter(name, nn.Parameter(torch.zeros(n_sets, n_pairs)))
        for name in ("decay_i", "decay_v"):
            self.register_parameter(name, nn.Parameter(torch.zeros(n_sets, n)))
        self.theta0 = nn.Parameter(torch.ones(n_sets, n), requires_grad=train_thresholds)
        self.thresh_add = nn.Parameter(torch.zeros(n_sets, n), requires_grad=iwta)
        self.input_scale = nn.Parameter(torch.full((n_sets,), -0.005, dtype=torch.float64))
        self.tau = nn.Parameter(torch.full((n_sets,), 0.5))
        self.gain = nn.Parameter(torch.ones(n_sets))
        self.register_buffer("out_scale", torch.full((n_sets,), -10000.0))
        self.register_buffer("slope_sign", pair_signs(n))
        out_sign = derivative_output_signs(derivative_groups) if derivative_groups else pair_signs(n)
        self.register_buffer("out_sign", out_sign)

    @property
    def n_units(self) -> int:
        return 2 * self.n_pairs

    def unit_arrays(self) -> dict[str, torch.Tensor]:
        """The deployed per-unit arrays [A, N] (``ARRAY_FIELDS`` of ``PathwayParams``), differentiable."""
        thresh_add = self.thresh_add if self.iwta else torch.zeros_like(self.thresh_add)
        return {
            "enc_offset": expand_pairs(self.enc_offset),
            "enc_slope": expand_pairs(self.enc_slope) * self.slope_sign,
            "w_in": expand_pairs(self.w_in),
            "decay_i": self.decay_i,
            "decay_v": self.decay_v,
            "theta0": self.theta0,
            "thresh_add": thresh_add,
            "counter_bound": counter_bound(self.theta0, thresh_add),
            "w_out": expand_pairs(self.w_out) * self.out_sign,
        }

    @torch.no_grad()
    def export(self, index: int) -> PathwayParams:
        """Parameter set ``index`` as deployed float32 values."""
        arrays = {
            k: v[index].detach().cpu().numpy().astype(np.float32) for k, v in self.unit_arrays().items()
        }
        return PathwayParams(
            input_scale=float(self.input_scale[index]),
            tau=np.float32(self.tau[index].item()),
            gain=np.float32(self.gain[index].item()),
            out_scale=np.float32(self.out_scale[index].item()),
            **arrays,
        )

    @torch.no_grad()
    def load(self, index: int, params: PathwayParams, where: str) -> None:
        """Set parameter set ``index`` from deployed values; ``where`` names the pathway in errors.

        Raises ValueError when the arrays do not follow this pathway's pair layout (they must round-trip)."""
        if params.n_units != self.n_units:
            raise ValueError(f"{where}: {params.n_units} units, this network has {self.n_units}")
        even, odd = slice(0, None, 2), slice(1, None, 2)
        pair_sign = self.out_sign[even].numpy()
        checks = {
            "enc_offset": (params.enc_offset[even], params.enc_offset[odd]),
            "enc_slope": (params.enc_slope[even], -params.enc_slope[odd]),
            "w_in": (params.w_in[even], params.w_in[odd]),
            "w_out": (params.w_out[even] * pair_sign, -params.w_out[odd] * pair_sign),
        }
        for name, (first, second) in checks.items():
            if not np.array_equal(first, second):
                bad = int(np.flatnonzero(first != second)[0])
                raise ValueError(
                    f"{where}: {name} of pair {bad} does not follow the pair layout (tied values)"
                )
            getattr(self, name)[index] = torch.from_numpy(first.astype(np.float32))
        for name in PER_NEURON:
            getattr(self, name)[index] = torch.from_numpy(np.array(getattr(params, name), dtype=np.float32))
        if not self.iwta and np.any(params.thresh_add != 0):
            raise ValueError(f"{where}: has threshold adaptation but this pathway has none")
        expected_bound = counter_bound(self.theta0[index], self.thresh_add[index]).numpy()
        if not np.allclose(expected_bound, params.counter_bound, rtol=1e-6, atol=0.0):
            raise ValueError(f"{where}: counter_bound is not theta0 / thresh_add, which this network assumes")
        self.input_scale[index] = params.input_scale
        self.tau[index] = float(params.tau)
        self.gain[index] = float(params.gain)
        self.out_scale[index] = float(params.out_scale)
