import pytest
import torch

from training.snn.derivative import derivative_output_signs, lag_steps, matched_input_weight
from training.snn.encoder import encode, pair_partner
from training.snn.iwta import adapted_threshold, counter_bound, counter_step, iwta_current_and_drift
from training.snn.lif import LifState, lif_step
from training.snn.readout import leaky_readout, scale_output


def test_lif_two_steps_by_hand():
    state = LifState(torch.tensor([0.5]), torch.tensor([0.2]))
    di, dv, theta = torch.tensor([0.5]), torch.tensor([0.9]), torch.tensor([1.0])
    s, state = lif_step(state, torch.tensor([1.0]), di, dv, theta)
    # c = 0.5*0.5 + 1 = 1.25; v = 0.2*0.9 + 1.25 = 1.43 -> spike, v = 0.43
    assert s.item() == 1.0
    assert state.current.item() == pytest.approx(1.25)
    assert state.voltage.item() == pytest.approx(0.43, abs=1e-6)
    s, state = lif_step(state, torch.tensor([0.0]), di, dv, theta)
    # c = 0.625; v = 0.43*0.9 + 0.625 = 1.012 -> spike, v = 0.012
    assert s.item() == 1.0
    assert state.voltage.item() == pytest.approx(0.012, abs=1e-6)
    s, state = lif_step(state, torch.tensor([0.0]), di, dv, theta)
    # c = 0.3125; v = 0.0108 + 0.3125 = 0.3233 -> no spike, no reset
    assert s.item() == 0.0
    assert state.voltage.item() == pytest.approx(0.3233, abs=1e-6)


def test_spike_at_exact_threshold_and_soft_reset_keeps_excess():
    state = LifState(torch.zeros(2), torch.zeros(2))
    s, state = lif_step(
        state, torch.tensor([1.0, 2.5]), torch.zeros(2), torch.zeros(2), torch.tensor([1.0, 1.0])
    )
    assert s.tolist() == [1.0, 1.0]  # v >= θ spikes at equality
    assert state.voltage.tolist() == [0.0, 1.5]  # one spike per step; the excess stays


def test_detached_reset_changes_only_the_gradient():
    def run(detach):
        theta = torch.tensor([1.0], requires_grad=True)
        w = torch.tensor([1.3], requires_grad=True)
        state = LifState(torch.zeros(1), torch.zeros(1))
        total = 0
        for _ in range(4):
            s, state = lif_step(
                state, w, torch.tensor([0.5]), torch.tensor([0.8]), theta, detach_reset=detach
            )
            total = total + s
        total.sum().backward()
        return total.item(), w.grad.item(), theta.grad.item()

    detached, attached = run(True), run(False)
    assert detached[0] == attached[0]
    assert detached[1] != attached[1]
    assert detached[2] != 0.0  # θ keeps its gradient through the reset


def test_encoder_is_strict_and_has_gradient():
    x = torch.tensor([0.0, 0.0, 0.0, 0.0])
    offset = torch.tensor([0.5, 0.5, 0.5, 0.5], requires_grad=True)
    slope = torch.tensor([0.7, -0.7, 0.7, -0.7])
    uniforms = torch.tensor([0.5, 0.4, 0.6, 0.49])
    e = encode(x, offset, slope, uniforms, 2.0)
    assert e.tolist() == [0.0, 1.0, 0.0, 1.0]  # tuned 0.5 > U strictly
    e.sum().backward()
    assert torch.all(offset.grad > 0)


def test_pair_partner_swaps_within_pairs():
    assert pair_partner(torch.tensor([1.0, 2.0, 3.0, 4.0])).tolist() == [2.0, 1.0, 4.0, 3.0]


def test_iwta_drift_and_clamp():
    theta0 = torch.tensor([1.0, 1.0])
    k = torch.tensor([1 / 3, 1 / 3])
    bound = counter_bound(theta0, k)
    assert bound.tolist() == pytest.approx([3.0, 3.0])
    encoded = torch.tensor([1.0, 0.0])  # the positive unit fires, the negative one does not
    current, drift = iwta_current_and_drift(encoded, torch.tensor([0.4, 0.4]))
    assert current.tolist() == pytest.approx([0.4, 0.4])  # both units drive both neurons
    assert drift.tolist() == [-1.0, 1.0]
    counter = torch.zeros(2)
    trace = []
    for _ in range(5):
        counter = counter_step(counter, drift, bound)
        trace.append(counter.tolist())
    assert [t[0] for t in trace] == pytest.approx([-1, -2, -3, -3, -3])
    assert [t[1] for t in trace] == pytest.approx([1, 2, 3, 3, 3])
    assert adapted_threshold(theta0, k, counter).tolist() == pytest.approx([0.0, 2.0], abs=1e-6)


def test_no_adaptation_means_zero_bound():
    assert counter_bound(torch.tensor([1.0]), torch.tensor([0.0])).tolist() == [0.0]


def test_leaky_readout_by_hand():
    acc = torch.tensor([[1.0], [0.0], [0.0], [2.0]])
    y, last = leaky_readout(acc, torch.zeros(1), torch.tensor([0.5]))
    assert y.flatten().tolist() == [0.5, 0.25, 0.125, 1.0625]
    assert last.item() == 1.0625
    assert scale_output(torch.tensor([0.5]), torch.tensor([2.0]), torch.tensor([-10000.0])).item() == -10000.0


def test_derivative_layout_helpers():
    assert derivative_output_signs(2).tolist() == [1, -1, 1, -1, -1, 1, -1, 1]
    assert lag_steps(0.8) == pytest.approx(4.0)
    assert matched_input_weight(0.8) == pytest.approx(0.2)
    with pytest.raises(ValueError):
        lag_steps(1.0)
