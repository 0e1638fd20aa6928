"""The fused window node (training/snn/fused.py) against the same network composed under autograd.

Forward: the same draws give bit-identical terms and state. Backward: the hand-written adjoint gives the
gradients autograd computes through the composed modules (equal up to float summation order), for every
parameter, the carried state and the option combinations, including counters that sit exactly on their
bound (where torch's min/max split the gradient in halves).
"""

from __future__ import annotations

import pytest
import torch

from training.pid import DEFAULT_RATE_GAINS
from training.snn import fused
from training.snn.modules import ControllerState, SpikingRateController, init_from_pid
from training.snn.params import InputKind

GROUPS = {"p": 3, "i": 3, "d": 3}  # N = 6 + 6 + 12 units per axis: small, every code path


def _inputs(steps: int, batch: int, n_axes: int, seed: int, amplitude: float = 60.0):
    generator = torch.Generator().manual_seed(seed)
    setpoint = amplitude * torch.randn(steps, batch, n_axes, generator=generator).cumsum(0) / steps**0.5
    measured = setpoint + 20.0 * torch.randn(steps, batch, n_axes, generator=generator)
    return setpoint, measured


def _pair(fused_flag: bool, seed: int = 0, **options) -> SpikingRateController:
    model = SpikingRateController(groups=GROUPS, fused=fused_flag, **options)
    init_from_pid(model, DEFAULT_RATE_GAINS, seed=seed, quiet_encoders=("p", "d"))
    generator = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():  # move every parameter off its tidy initial value, identically for both
        for name, p in model.named_parameters():
            if p.dtype == torch.float32 and "out" not in name:
                p.mul_(1.0 + 0.1 * torch.rand(p.shape, generator=generator))
    return model


def _run(model, setpoint, measured, seed, state=None):
    model.zero_grad(set_to_none=True)
    terms, last = model(setpoint, measured, state=state, generator=torch.Generator().manual_seed(seed))
    loss = (terms / 1000.0).pow(2).mean() + sum(s.pow(2).mean() for s in last)
    loss.backward()
    grads = {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}
    return terms.detach(), [s.detach() for s in last], grads


def _assert_close_grads(got: dict, want: dict) -> None:
    assert got.keys() == want.keys()
    for name in want:
        scale = want[name].abs().max().clamp(min=1e-12)
        assert (got[name] - want[name]).abs().max() <= 2e-5 * scale, name


@pytest.mark.parametrize(
    "options",
    [
        {"stratified_draws": True},
        {"stratified_draws": False},
        {"stratified_draws": True, "detach_reset": False},
        {"iwta_mask": 0b011, "input_kind": (InputKind.ERROR, InputKind.MEASUREMENT, InputKind.ERROR)},
        {"iwta_mask": 0, "train_thresholds": True, "surrogate_alpha": 5.0},
        {"axes": (1,), "train_thresholds": True},
    ],
)
def test_train_fused_matches_composed_values_and_gradients(options):
    n_axes = len(options.get("axes", (0, 1, 2)))
    setpoint, measured = _inputs(70, 3, n_axes, seed=4)
    fused_run = _run(_pair(True, **options), setpoint, measured, seed=9)
    composed_run = _run(_pair(False, **options), setpoint, measured, seed=9)
    assert torch.equal(fused_run[0], composed_run[0])  # terms, bit for bit
    for got, want in zip(fused_run[1], composed_run[1], strict=True):
        assert torch.equal(got, want)  # final state
    assert fused_run[2]  # some gradients at all
    _assert_close_grads(fused_run[2], composed_run[2])


def test_train_fused_counter_ties_at_the_bound_split_the_gradient_like_autograd():
    # B = θ0/k = 4 exactly: the integer-valued counter reaches ±4 and sits there whenever the drift is 0,
    # a tie in min(max(r, −B), B) at every such step.
    setpoint, measured = _inputs(120, 4, 3, seed=2, amplitude=400.0)
    runs = []
    for flag in (True, False):
        model = _pair(flag, train_thresholds=True)
        with torch.no_grad():
            model.pathways["i"].thresh_add.fill_(0.25)
            model.pathways["i"].theta0.fill_(1.0)
        runs.append(_run(model, setpoint, measured, seed=3))
        counter = runs[-1][1][2]
        assert (counter.abs() == 4.0).any()  # saturated counters are there to test
    assert torch.equal(runs[0][0], runs[1][0])
    _assert_close_grads(runs[0][2], runs[1][2])
    assert runs[0][2]["pathways.i.thresh_add"].abs().max() > 0


def test_train_fused_gradient_reaches_a_carried_state():
    setpoint, measured = _inputs(40, 2, 3, seed=6)
    grads = []
    for flag in (True, False):
        model = _pair(flag)
        with torch.no_grad():
            warm, state = model(setpoint, measured, generator=torch.Generator().manual_seed(1))
        state = ControllerState(*(s.clone().requires_grad_() for s in state))
        terms, _ = model(setpoint, measured, state=state, generator=torch.Generator().manual_seed(2))
        (terms / 1000.0).pow(2).mean().backward()
        grads.append([s.grad for s in state])
    for got, want in zip(*grads, strict=True):
        assert got is not None and got.abs().max() > 0
        assert (got - want).abs().max() <= 2e-5 * want.abs().max()


def test_train_fused_windows_longer_than_a_checkpoint_chunk_and_no_grad_agree():
    assert fused.CHECKPOINT_STEPS < 70  # the parametrised test above spans several chunks
    setpoint, measured = _inputs(37, 2, 3, seed=8)
    model = _pair(True)
    with torch.no_grad():
        plain, _ = model(setpoint, measured, generator=torch.Generator().manual_seed(5))
    graph, _ = model(setpoint, measured, generator=torch.Generator().manual_seed(5))
    assert torch.equal(plain, graph.detach())


def test_train_fused_leaves_the_thread_count_alone():
    before = torch.get_num_threads()
    setpoint, measured = _inputs(5, 2, 3, seed=1)
    model = _pair(True)
    terms, _ = model(setpoint, measured)
    terms.sum().backward()
    assert torch.get_num_threads() == before


def test_train_fused_same_loss_curve_as_composed_over_optimiser_steps():
    setpoint, measured = _inputs(60, 3, 3, seed=12)
    curves = []
    for flag in (True, False):
        model = _pair(flag, stratified_draws=True)
        optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
        losses = []
        for step in range(4):
            optimiser.zero_grad()
            terms, _ = model(setpoint, measured, generator=torch.Generator().manual_seed(step))
            loss = (terms / 1000.0).pow(2).mean()
            loss.backward()
            optimiser.step()
            losses.append(loss.item())
        curves.append(losses)
    assert curves[0] == pytest.approx(curves[1], rel=1e-4)
    assert curves[0][0] != curves[0][-1]  # the parameters did move
