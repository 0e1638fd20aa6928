"""Integral pathways on the double integrator: PD only, PD + recurrent integrator, PD + IWTA.

Each controller is the project's network (``training.snn.modules``) on the plant of ``plant.py``:

- ``pd``: the P and D pathways; the I term is left out of the command.
- ``recurrent``: P and D as above, the integral from ``recurrent.RecurrentIntegrator``.
- ``iwta``: all three pathways, the integral the product's IWTA pathway.

Each is initialised from its conventional counterpart (``init_from_pid``; the PD for ``pd``, the PID for
the other two), then trained by BPTT with the project's loss (``training.loss.control_loss``: MSE and
1 − ρ per term on targets scaled by their standard deviation, plus the range penalty and, for IWTA, the
saturation tie) on closed-loop runs of that conventional controller, in truncated windows with the state
carried (the product's stream batching). Then each closes the loop on the benchmark: x0 = [0.3, 0],
setpoint 0, disturbance g = 4, for ``duration_s``. The controller first runs ``warmup_s`` on the plant
held at x0 (so the D pathway's fast and slow groups agree at release, as the conventional PD's previous
error does), then its integral memory is cleared and the plant released.

Reported per controller (over ``runs`` encoder-noise seeds, simulated as one batch)::

    e_ss       = mean(y − r) over the last ``tail_s`` seconds (mean over runs; per run in ``e_ss_runs``)
    settling_s = first time after which |y − y_final| stays within max(0.05·|y0 − y_final|, 0.01)
                 for good, y_final the tail mean (the run-mean response); None if it never settles
                 (5 %, not 2 %: the encoders' noise keeps the response moving by about ±0.01)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from training.experiments.plant import (
    C_IN,
    C_OUT,
    DT,
    RATE_HZ,
    PlantGains,
    plant_step,
    simulate_conventional,
    teacher_episodes,
)
from training.experiments.recurrent import RecurrentIntegrator, init_recurrent_from_pid
from training.loss import LossWeights, control_loss, weighted_penalty
from training.snn.derivative import lag_steps, matched_input_weight
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import (
    integral_saturation,
    pid_integral_limits,
    project_hard_ranges,
    range_penalty,
    saturation_penalty,
)

CONTROLLERS = ("pd", "recurrent", "iwta")


@dataclass(frozen=True)
class IntegratorConfig:
    groups: int = 40  # groups per pathway, as the product
    train_steps: int = 12  # optimiser steps per controller
    window_steps: int = 250
    episode_steps: int = 1500
    batch: int = 6
    lr: float = 1e-4  # 3e-4 already moves the PD's gain (e_ss −0.14): a fine-tune, not a refit
    duration_s: float = 12.0
    tail_s: float = 4.0
    runs: int = 4
    x0: tuple[float, float] = (0.3, 0.0)
    disturbance: float = 4.0
    loop_gain: float = 1.0  # the recurrent group's initial mean-field loop gain
    derivative_slow_decay: float = 0.97  # the D band for a ~1 Hz loop (the product's 0.8 suits 500 Hz rates)
    derivative_tau: float = 0.95
    warmup_s: float = 0.5  # the controller runs on the held plant first; then its integral is reset
    seed: int = 1
    gains: PlantGains = field(default_factory=PlantGains)


class Controller:
    """One SNN controller on the plant: ``net`` (P, D and maybe IWTA I) plus an optional recurrent I."""

    def __init__(self, kind: str, net: SpikingRateController, recurrent: RecurrentIntegrator | None) -> None:
        if kind not in CONTROLLERS:
            raise ValueError(f"unknown controller {kind!r}; choose from {', '.join(CONTROLLERS)}")
        self.kind, self.net, self.recurrent = kind, net, recurrent

    def parameters(self):
        yield from self.net.parameters()
        if self.recurrent is not None:
            yield from self.recurrent.parameters()

    def reset_integral(self, state):
        """``state`` with the integral's memory cleared (I units of ``net``, the recurrent group, and the
        I readout), as the Crazyflie's ``pidReset`` clears the PID's integral at take-off."""
        net_state, rec_state = state
        i_units = (self.net.unit_pathway == 1).to(net_state.current.dtype)
        keep = 1.0 - i_units
        readout = net_state.readout.clone()
        readout[..., 1] = 0.0
        net_state = type(net_state)(
            net_state.current * keep, net_state.voltage * keep, net_state.counter * keep, readout
        )
        if rec_state is not None:
            rec_state = self.recurrent.initial_state(rec_state.current.shape[0])
        return net_state, rec_state

    def terms(self, error_net: torch.Tensor, state, generator) -> tuple[torch.Tensor, object]:
        """error_net [T, B] (network units) -> P, I, D [T, B, 3] (command units; I = 0 for ``pd``)."""
        net_state, rec_state = state if state is not None else (None, None)
        zeros = torch.zeros_like(error_net).unsqueeze(-1)
        out, net_state = self.net(error_net.unsqueeze(-1), zeros, net_state, generator)
        p, i, d = out[:, :, 0, 0], out[:, :, 0, 1], out[:, :, 0, 2]
        if self.kind == "pd":
            i = torch.zeros_like(i)
        elif self.kind == "recurrent":
            i, rec_state = self.recurrent(error_net, rec_state, generator)
        return torch.stack([p, i, d], dim=-1), (net_state, rec_state)


def build_controller(kind: str, config: IntegratorConfig) -> Controller:
    """The controller ``kind`` initialised from its conventional counterpart (module docstring)."""
    counterpart = config.gains.pd() if kind == "pd" else config.gains
    gains = counterpart.network_gains()
    groups = {"p": config.groups, "i": config.groups, "d": config.groups}
    net = SpikingRateController(axes=(0,), groups=groups, iwta_mask=0b010 if kind == "iwta" else 0)
    init_from_pid(net, gains, rate_hz=RATE_HZ, seed=config.seed, quiet_encoders=("p", "d"))
    tune_derivative_band(net, gains["roll"].kd, config.derivative_slow_decay, config.derivative_tau)
    if kind != "iwta":  # the I pathway of ``net`` is unused: freeze it
        for param in net.pathways["i"].parameters():
            param.requires_grad_(False)
    recurrent = None
    if kind == "recurrent":
        recurrent = RecurrentIntegrator(n_pairs=config.groups)
        g = gains["roll"]
        init_recurrent_from_pid(recurrent, g.ki, g.i_limit, RATE_HZ, config.loop_gain, seed=config.seed)
    return Controller(kind, net, recurrent)


@torch.no_grad()
def tune_derivative_band(net: SpikingRateController, kd: float, slow_decay: float, tau: float) -> None:
    """Move the D pathway's slow group to decay ``slow_decay`` and its readout to ``tau``, keeping the
    derivative gain of ``init_from_pid``: slow pairs' input weights matched to their decay (equal DC gain,
    ``derivative.matched_input_weight``) and ΣW_out = k_d·rate/(g·O·G·L) with the new lag L.

    Why: the derivative's white-noise gain is ∝ 1/L. The product's slow decay 0.8 (L = 4 steps) passes the
    Crazyflie rate loop's band; this plant's loop crosses over near 1 Hz, where L = 32 steps (65 ms) costs
    little phase and cuts the encoder noise in the D term about eightfold."""
    path = net.pathways["d"]
    half = path.n_pairs // 2
    for index in range(path.n_sets):
        # Pair rate difference per unit of input: β·x for a quiet encoder (α = 0: one unit fires), 2β·x else
        slope = float(path.enc_slope[index].mean())
        quiet = float(path.enc_offset[index].abs().max()) == 0.0
        rate_gain = (1.0 if quiet else 2.0) * slope * float(path.input_scale[index])
        jitter = path.decay_i[index, 2 * half :: 2] - path.decay_i[index, 2 * half :: 2].min()
        pair_decay = torch.cat([torch.zeros(half), (slow_decay + jitter).clamp(max=0.999)])
        path.decay_i[index] = pair_decay.repeat_interleave(2)
        path.w_in[index] = torch.tensor([matched_input_weight(float(d)) for d in pair_decay])
        path.tau[index] = tau
        total = kd * RATE_HZ / (float(path.out_scale[index]) * rate_gain * lag_steps(slow_decay))
        path.w_out[index] = max(total, 1e-3) / half


def _adam_groups(controller: Controller) -> list[dict]:
    """Adam groups; small-by-nature tensors get a relative learning rate (as ``training.train`` does)."""
    relative = ("input_scale", "thresh_add", "w_out", "w_in", "recurrent")
    groups = []
    modules = [controller.net] + ([controller.recurrent] if controller.recurrent is not None else [])
    for module in modules:
        for name, param in module.named_parameters():
            if not param.requires_grad:
                continue
            magnitude = float(param.detach().abs().mean()) if name.split(".")[-1] in relative else 1.0
            groups.append({"params": [param], "lr_scale": magnitude if magnitude > 0 else 1.0})
    return groups


@torch.no_grad()
def _project(controller: Controller) -> None:
    project_hard_ranges(controller.net)
    if controller.recurrent is not None:
        rec = controller.recurrent
        for param in (rec.decay_i, rec.decay_v, rec.tau):
            param.clamp_(0.0, 1.0)


def train_controller(
    controller: Controller,
    config: IntegratorConfig,
    progress: Callable[[str], None] | None = None,
) -> list[float]:
    """BPTT on closed-loop runs of the conventional counterpart; returns the loss of every step."""
    counterpart = config.gains.pd() if controller.kind == "pd" else config.gains
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed + 2)
    episode = teacher_episodes(counterpart, config.batch, config.episode_steps, rng)
    error = torch.tensor(episode.error * C_IN, dtype=torch.float32)
    target = torch.tensor(episode.terms / C_OUT, dtype=torch.float32)
    scored = [0, 2] if controller.kind == "pd" else [0, 1, 2]
    scale = target[..., scored].std(dim=(0, 1)).clamp(min=1.0).unsqueeze(0)  # [1, terms]
    weights = LossWeights()
    limits = pid_integral_limits(controller.net, counterpart.network_gains())
    groups = _adam_groups(controller)
    optimizer = torch.optim.Adam(groups, lr=config.lr)
    for group in groups:
        group["lr"] = config.lr * group["lr_scale"]
    windows = config.episode_steps // config.window_steps
    state, losses = None, []
    for step in range(config.train_steps):
        window = step % windows
        if window == 0:
            state = None
        chunk = slice(window * config.window_steps, (window + 1) * config.window_steps)
        out, state = controller.terms(error[chunk], state, generator)
        state = _detach(state)
        penalty = range_penalty(controller.net)
        if controller.kind == "iwta":
            penalty = weighted_penalty(penalty, saturation_penalty(controller.net, limits), weights)
        parts = control_loss(
            out[..., scored].unsqueeze(2), target[chunk][..., scored].unsqueeze(2), scale, penalty, weights
        )
        optimizer.zero_grad()
        parts.total.backward()
        torch.nn.utils.clip_grad_norm_([p for g in groups for p in g["params"]], 1.0)
        optimizer.step()
        _project(controller)
        losses.append(float(parts.total.detach()))
        if progress is not None:
            progress(f"{controller.kind}: step {step + 1}/{config.train_steps} loss {losses[-1]:.4f}")
    return losses


def _detach(state):
    net_state, rec_state = state
    rec_state = None if rec_state is None else type(rec_state)(*(x.detach() for x in rec_state))
    return net_state.detach(), rec_state


@torch.no_grad()
def closed_loop(controller: Controller, config: IntegratorConfig) -> dict[str, np.ndarray]:
    """The benchmark run (module docstring) for ``config.runs`` noise seeds as one batch.

    Returns time [T], position [T, runs] and terms [T, runs, 3] (plant units)."""
    steps = int(round(config.duration_s / DT))
    runs = config.runs
    generator = torch.Generator().manual_seed(config.seed + 1000)
    state_x = np.tile(np.array(config.x0, dtype=np.float64), (runs, 1))
    disturbance = np.full(runs, config.disturbance)
    positions, terms = np.empty((steps, runs)), np.empty((steps, runs, 3))
    state = None
    if config.warmup_s > 0:  # the plant held at x0 while the controller runs: no derivative kick at release
        held = torch.full((int(round(config.warmup_s / DT)), runs), -config.x0[0] * C_IN)
        _, state = controller.terms(held, None, generator)
        state = controller.reset_integral(state)
    for t in range(steps):
        positions[t] = state_x[:, 0]
        error_net = torch.tensor(-state_x[:, 0] * C_IN, dtype=torch.float32).unsqueeze(0)
        out, state = controller.terms(error_net, state, generator)
        terms[t] = out[0].numpy() * C_OUT
        state_x = plant_step(state_x, terms[t].sum(axis=1), disturbance)
        if not np.all(np.isfinite(state_x)):
            raise FloatingPointError(f"{controller.kind}: the closed loop diverged at t = {t * DT:.2f} s")
    return {"time_s": np.arange(steps) * DT, "position": positions, "terms": terms}


def conventional_references(config: IntegratorConfig) -> dict[str, np.ndarray]:
    """The benchmark under the conventional PD and PID themselves: time [T] and positions [T]."""
    steps = int(round(config.duration_s / DT))
    x0, g = np.array([config.x0]), np.array([config.disturbance])
    out = {"time_s": np.arange(steps) * DT}
    for name, gains in (("PD (conventional)", config.gains.pd()), ("PID (conventional)", config.gains)):
        out[name] = simulate_conventional(gains, x0, g, np.zeros((steps, 1))).position[:, 0]
    return out


def settling_time(time_s: np.ndarray, response: np.ndarray, final: float) -> float | None:
    """First time after which |response − final| stays within max(5 % of the initial offset, 0.01)."""
    band = max(0.05 * abs(response[0] - final), 0.01)
    outside = np.flatnonzero(np.abs(response - final) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(response) - 1:
        return None
    return float(time_s[outside[-1] + 1])


def summarise(run: dict[str, np.ndarray], config: IntegratorConfig) -> dict:
    tail = run["time_s"] >= run["time_s"][-1] - config.tail_s
    e_runs = run["position"][tail].mean(axis=0)  # setpoint 0: e = y − r = y
    mean_response = run["position"].mean(axis=1)
    final = float(mean_response[tail].mean())
    return {
        "e_ss": float(e_runs.mean()),
        "e_ss_runs": [float(v) for v in e_runs],
        "settling_s": settling_time(run["time_s"], mean_response, final),
        "tail_std": float(run["position"][tail].std()),
    }


def run_integrator_experiment(
    config: IntegratorConfig = IntegratorConfig(),
    kinds: tuple[str, ...] = CONTROLLERS,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict, dict]:
    """Build, train and run each controller. Returns (summary per kind, trace per kind)."""
    torch.manual_seed(config.seed)
    summary, traces = {}, {}
    for kind in kinds:
        controller = build_controller(kind, config)
        losses = train_controller(controller, config, progress) if config.train_steps else []
        trace = closed_loop(controller, config)
        traces[kind] = trace
        summary[kind] = summarise(trace, config) | {
            "train_loss_first": losses[0] if losses else None,
            "train_loss_last": losses[-1] if losses else None,
        }
        if kind == "iwta":
            saturation = float(integral_saturation(controller.net)[0].detach()) * C_OUT
            summary[kind]["integral_saturation"] = saturation
    return summary, traces
