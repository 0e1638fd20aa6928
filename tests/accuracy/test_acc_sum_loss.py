"""The loss term on P + I + D (training.loss, ``loss_sum``): it scores the pathways' errors together, so
errors that cancel in the sum cost nothing there and errors that add cost their sum."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neurocf_common.errors import UserFacingError
from training.config import resolve_config
from training.loss import LossWeights, control_loss
from training.train import sum_scales
from training.windows import FlightSeries


def _target(steps: int = 400) -> torch.Tensor:
    t = torch.linspace(0, 8, steps)
    terms = torch.stack([torch.sin(t) * 1000, torch.cos(0.5 * t) * 500, torch.sin(3 * t) * 200], dim=-1)
    return terms.reshape(steps, 1, 1, 3)


def test_errors_that_cancel_in_the_sum_cost_only_their_per_term_mse():
    target = _target()
    bump = torch.sin(torch.linspace(0, 50, target.shape[0])).reshape(-1, 1, 1) * 300
    cancelling = target.clone()
    cancelling[..., 0] += bump
    cancelling[..., 2] -= bump
    adding = target.clone()
    adding[..., 0] += bump
    adding[..., 2] += bump
    scale, sum_scale, zero = torch.full((1, 3), 1000.0), torch.tensor([1000.0]), torch.zeros(())
    off = LossWeights()
    on = LossWeights(sum=2.0)
    cancel_parts = control_loss(cancelling, target, scale, zero, off)
    add_parts = control_loss(adding, target, scale, zero, off)
    assert cancel_parts.mse[0].tolist() == pytest.approx(add_parts.mse[0].tolist())  # alike per term
    base_cancel, base_add = cancel_parts.total, add_parts.total
    with_sum_cancel = control_loss(cancelling, target, scale, zero, on, sum_scale)
    with_sum_add = control_loss(adding, target, scale, zero, on, sum_scale)
    assert with_sum_cancel.total.item() == pytest.approx(base_cancel.item(), abs=1e-5)
    assert with_sum_cancel.sum_rho[0].item() == pytest.approx(1.0, abs=1e-6)
    # adding: the sum is off by 2·bump, MSE (2·bump/1000)², plus 1 − ρ of the sum, times w_sum = 2
    expected_mse = float(((2 * bump / 1000.0) ** 2).mean())
    rho = with_sum_add.sum_rho[0].item()
    assert rho < 0.99
    extra = with_sum_add.total.item() - base_add.item()
    assert extra == pytest.approx(2.0 * (expected_mse + (1.0 - rho)), rel=1e-4)


def test_the_sum_term_is_off_by_default_and_needs_its_scale():
    target = _target()
    parts = control_loss(target * 1.1, target, torch.ones(1, 3), torch.zeros(()))
    assert parts.sum_rho is None
    with pytest.raises(ValueError, match="sum_scale"):
        control_loss(target, target, torch.ones(1, 3), torch.zeros(()), LossWeights(sum=1.0))


def test_sum_scale_is_the_std_of_the_scored_target_sum():
    rng = torch.Generator().manual_seed(0)
    target = torch.randn(600, 2, 3, generator=rng).numpy() * [100.0, 50.0, 10.0]
    target[:100] = 1e6  # outside the scoring window: must not count
    zeros = np.zeros((600, 2), dtype=np.float32)
    flight = FlightSeries("f", None, zeros, zeros, target.astype(np.float32), 0, 100, 600)
    scale = sum_scales([flight])
    assert scale.shape == (2,)
    assert scale[0] == pytest.approx(float(target[100:].sum(axis=2)[:, 0].std()), rel=1e-4)


def test_a_negative_sum_weight_is_refused_with_its_source(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("loss_sum: -1\n")
    with pytest.raises(UserFacingError, match="bad.yaml.*loss_sum"):
        resolve_config(config_file=path)
