import math

import pytest
import torch

from training.snn.surrogate import smooth_spike, spike_fn


def test_forward_is_heaviside_with_spike_at_zero():
    u = torch.tensor([-1.0, -1e-7, 0.0, 1e-7, 1.0])
    assert spike_fn(u).tolist() == [0.0, 0.0, 1.0, 1.0, 1.0]


@pytest.mark.parametrize("alpha", [1.0, 2.0, 5.0])
def test_backward_matches_hand_values(alpha):
    u = torch.tensor([0.0, 0.5, -0.5, 2.0], dtype=torch.float64, requires_grad=True)
    spike_fn(u, alpha).sum().backward()
    expected = [(alpha / 2) / (1 + (math.pi / 2 * alpha * x) ** 2) for x in (0.0, 0.5, -0.5, 2.0)]
    assert u.grad.tolist() == pytest.approx(expected, rel=1e-12)
    if alpha == 2.0:  # by hand: 1/(1 + (π/2)^2) at u = 0.5
        assert u.grad[1].item() == pytest.approx(0.2884004, abs=1e-6)
        assert u.grad[0].item() == 1.0


def test_backward_is_the_derivative_of_the_smooth_function():
    u = torch.linspace(-3, 3, 61, dtype=torch.float64, requires_grad=True)
    spike_fn(u, 2.0).sum().backward()
    h = 1e-6
    with torch.no_grad():
        finite = (smooth_spike(u + h, 2.0) - smooth_spike(u - h, 2.0)) / (2 * h)
    assert torch.allclose(u.grad, finite, atol=1e-8)


def test_rejects_non_positive_alpha():
    with pytest.raises(ValueError, match="alpha"):
        spike_fn(torch.zeros(1), 0.0)


def test_matches_snntorch_atan():
    surrogate = pytest.importorskip("snntorch.surrogate")
    u = torch.linspace(-2, 2, 41)
    u_ours = u.clone().requires_grad_(True)
    u_theirs = u.clone().requires_grad_(True)
    ours = spike_fn(u_ours, 2.0)
    theirs = surrogate.atan(alpha=2.0)(u_theirs)
    ours.sum().backward()
    theirs.sum().backward()
    assert torch.allclose(u_ours.grad, u_theirs.grad, rtol=1e-6)
    nonzero = u != 0  # snnTorch spikes for u > 0 only; we (and the deck) for u >= 0
    assert torch.equal(ours[nonzero], theirs[nonzero])
