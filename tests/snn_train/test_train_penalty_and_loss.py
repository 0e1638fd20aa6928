import pytest
import torch

from training.loss import LossWeights, control_loss, pearson, weighted_penalty
from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import (
    format_parameter_table,
    integral_saturation,
    parameter_counts,
    pid_integral_limits,
    project_hard_ranges,
    range_penalty,
    saturation_penalty,
)


@pytest.fixture
def model():
    m = SpikingRateController()
    init_from_pid(m, DEFAULT_RATE_GAINS)
    return m


def test_penalty_is_zero_inside_and_linear_outside(model):
    assert range_penalty(model).item() == 0.0
    with torch.no_grad():
        model.pathways["p"].decay_i[0, 3] = 1.5
    assert range_penalty(model).item() == pytest.approx(0.5)
    with torch.no_grad():
        model.pathways["p"].decay_i[0, 3] = 2.0
        model.pathways["d"].w_out[1, 0] = -0.25
    assert range_penalty(model).item() == pytest.approx(1.0 + 0.25)
    project_hard_ranges(model)
    assert model.pathways["p"].decay_i[0, 3].item() == 1.0
    assert model.pathways["d"].w_out[1, 0].item() == -0.25  # not a hard range: only penalised


def test_penalty_has_gradient_outside(model):
    with torch.no_grad():
        model.pathways["i"].tau[2] = 1.2
    range_penalty(model).backward()
    assert model.pathways["i"].tau.grad[2].item() == pytest.approx(1.0)


def test_integral_saturation_tied_to_the_pid_at_init(model):
    limits = pid_integral_limits(model, DEFAULT_RATE_GAINS)
    assert limits.tolist() == pytest.approx([16650.0, 16650.0, 16.7 * 166.7], rel=1e-6)
    assert integral_saturation(model).tolist() == pytest.approx(limits.tolist(), rel=1e-5)
    assert saturation_penalty(model, limits).item() == 0.0
    with torch.no_grad():
        model.pathways["i"].w_out[0] *= 1.2  # roll saturates 20 % high: 15 % beyond the 5 % tolerance
    assert saturation_penalty(model, limits).item() == pytest.approx(0.15, abs=1e-5)


def test_parameter_counts_follow_the_layout(model):
    rows = {(r.term, r.name): r for r in parameter_counts(model)}
    assert rows[("p", "w_in")].trained == 3 * 40  # tied per pair
    assert rows[("p", "w_in")].deployed == 3 * 80
    assert rows[("d", "decay_v")].trained == 3 * 160
    assert rows[("p", "thresh_add")].trained == 0  # no IWTA in P
    assert rows[("i", "thresh_add")].trained == 3 * 80
    assert rows[("p", "theta0")].trained == 0  # thresholds fixed by default
    text = format_parameter_table(model)
    assert "total:" in text and "I " in text


def test_pearson_perfect_and_anti():
    x = torch.linspace(-1, 1, 50).reshape(50, 1)
    assert pearson(3 * x + 2, x, dims=(0,)).item() == pytest.approx(1.0, abs=1e-6)
    assert pearson(-x, x, dims=(0,)).item() == pytest.approx(-1.0, abs=1e-6)


def _series(values):
    return values.reshape(-1, 1, 1, 1).expand(-1, 1, 1, 3).contiguous()


def test_loss_terms():
    target = _series(torch.sin(torch.linspace(0, 6, 200)) * 1000)
    scale = torch.full((1, 3), 1000.0)
    zero = torch.zeros(())
    perfect = control_loss(target.clone(), target, scale, zero)
    assert perfect.total.item() == pytest.approx(0.0, abs=1e-6)
    anti = control_loss(-target, target, scale, zero, LossWeights(mse=0.0))
    assert anti.total.item() == pytest.approx(2.0, abs=1e-5)
    shifted = control_loss(target + 500, target, scale, torch.tensor(0.3))
    assert shifted.mse[0].tolist() == pytest.approx([0.25, 0.25, 0.25], rel=1e-5)  # (500/1000)^2
    assert shifted.total.item() == pytest.approx(0.25 + 0.0 + 0.3, abs=1e-5)


def test_constant_target_has_no_correlation_term():
    target = _series(torch.linspace(0, 1, 100))
    target[..., 2] = 0.0
    parts = control_loss(target * 2, target, torch.ones(1, 3), torch.zeros(()))
    assert parts.corr[0, 2].item() == 0.0
    assert torch.isnan(parts.rho[0, 2])


def test_weighted_penalty():
    w = LossWeights(penalty=2.0, saturation=3.0)
    assert weighted_penalty(torch.tensor(1.0), torch.tensor(0.5), w).item() == pytest.approx(3.5)
