"""The derivative sweep: train the D pathway on sines in one band, measure it on sines from 1 to 15 Hz.

The network is the project's (``training.snn.modules``), initialised from the Crazyflie's roll PID
(``init_from_pid``, quiet encoders); only the D pathway is trained and scored. Input and target::

    e(t)   = A·sin(2π·f·t + φ)               the rate error (deg/s), A = ``amplitude``
    D*(t)  = k_d·A·2π·f·cos(2π·f·t + φ)      the PID's D term on the true derivative (command units)

Training: BPTT with the project's loss (``control_loss`` on the D term: MSE plus 1 − ρ, plus the range
penalty), batches of sines with f uniform in the band and a random phase; each window starts from a zero
state and its first ``warmup_steps`` are not scored. Each sine's prediction and target are divided by
its own derivative's RMS, ``k_d·A·2πf/√2``, as the sweep's MSE is: with one scale for the whole band a
10 Hz sine weighs 25× a 2 Hz one, and a wide-band model learns its top end only.
Evaluation per frequency (``phases`` phases, the same noise stream for every model)::

    mse          = mean((D − D*)²) / var(D*)    normalised, so frequencies compare (1: no better than 0)
    pearson_loss = 1 − ρ(D, D*)

    over_2_10_hz = mean MSE, mean 1 − ρ and max/min MSE over 2–10 Hz (``band_summary``)
    dc_leak      = the D term's mean for a constant input of ``amplitude`` (command units): a derivative
                   has none; a leak is a proportional term that swamps the derivative at low frequency

Variants (``VARIANTS``): ``paper`` is the product's fast/slow layout (every slow pair at decay 0.8);
``spread`` keeps the same 40 fast + 40 slow pairs but spreads the slow pairs' lags log-uniformly
(``init_spread_derivative``), so the readout is a trained mix of band-passes with different corners;
``dctied`` is the paper's layout trained with the DC tie (``tie_derivative_dc``: after every optimiser
step each slow pair's input weight is set so that its DC gain equals its fast partner's), so training
cannot turn the pathway into a partly proportional one; ``spread-dctied`` combines the two.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from training.loss import LossWeights, control_loss
from training.pid import DEFAULT_RATE_GAINS
from training.snn.derivative import lag_steps, matched_input_weight
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import project_hard_ranges, range_penalty

RATE_HZ = 500.0
VARIANTS = ("paper", "spread", "dctied", "spread-dctied")
BANDS = {"5-7": (5.0, 7.0), "2-10": (2.0, 10.0)}
EVAL_FREQS_HZ = tuple(float(f) for f in range(1, 16))


@dataclass(frozen=True)
class DerivativeConfig:
    groups: int = 40
    amplitude: float = 80.0  # deg/s: within the quiet encoder's linear range (|x| < 1/β at S = 0.005)
    train_steps: int = 40
    batch: int = 8
    window_steps: int = 300
    warmup_steps: int = 100
    lr: float = 3e-3
    eval_steps: int = 1000
    phases: int = 4
    spread_lags: tuple[float, float] = (1.0, 40.0)  # slow-pair lags (steps) of the ``spread`` variant
    seed: int = 1


def sines(freq_hz: torch.Tensor, phase: torch.Tensor, steps: int, amplitude: float):
    """Inputs e [T, B] and true-derivative D* / k_d [T, B] for per-sequence frequency and phase [B]."""
    t = torch.arange(steps, dtype=torch.float64).unsqueeze(1) / RATE_HZ
    angle = 2.0 * math.pi * freq_hz.double().unsqueeze(0) * t + phase.double().unsqueeze(0)
    value = amplitude * torch.sin(angle)
    slope = amplitude * 2.0 * math.pi * freq_hz.double().unsqueeze(0) * torch.cos(angle)
    return value.float(), slope.float()


def build_derivative_net(variant: str, config: DerivativeConfig) -> SpikingRateController:
    """The controller with a trainable D pathway only (P and I: one group each, frozen)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown derivative variant {variant!r}; choose from {', '.join(VARIANTS)}")
    net = SpikingRateController(axes=(0,), groups={"p": 1, "i": 1, "d": config.groups})
    init_from_pid(net, DEFAULT_RATE_GAINS, rate_hz=RATE_HZ, seed=config.seed, quiet_encoders=("p", "d"))
    if variant.startswith("spread"):
        init_spread_derivative(net, DEFAULT_RATE_GAINS["roll"].kd, config.spread_lags)
    for term in ("p", "i"):
        for param in net.pathways[term].parameters():
            param.requires_grad_(False)
    return net


@torch.no_grad()
def init_spread_derivative(net: SpikingRateController, kd: float, lags: tuple[float, float]) -> None:
    """Slow pairs with log-uniform lags L_k in ``lags`` (decay δ_k = L_k/(1 + L_k)), inputs DC-matched.

    Pair k of the slow group turns the encoder rate r into W_k·(r − LP_k(r)) ≈ W_k·L_k·dr/dt below its
    corner (1 − δ_k)·rate/2π; above it, it passes W_k·r. Each pair gets the same share of the derivative
    gain, W_k = G_D/(K·L_k) with G_D = k_d·rate/(g·O·G) the gain of ``init_from_pid``, so short lags
    (wide band, noisy) carry large weights and long lags (narrow band, smooth) small ones; training then
    sets the mix. The fast group is the product's (relays, δi = 0). Same neuron count as the paper's D."""
    path = net.pathways["d"]
    half = path.n_pairs // 2
    lo, hi = lags
    if not 0.0 < lo < hi:
        raise ValueError(f"spread lags must satisfy 0 < low < high, got {lags}")
    lag = torch.logspace(math.log10(lo), math.log10(hi), half)
    slow_decay = lag / (1.0 + lag)
    for index in range(path.n_sets):
        slope = float(path.enc_slope[index].mean())
        quiet = float(path.enc_offset[index].abs().max()) == 0.0
        rate_gain = (1.0 if quiet else 2.0) * slope * float(path.input_scale[index])
        pair_decay = torch.cat([torch.zeros(half), slow_decay])
        path.decay_i[index] = pair_decay.repeat_interleave(2)
        path.w_in[index] = torch.tensor([matched_input_weight(float(d)) for d in pair_decay])
        gain = kd * RATE_HZ / (float(path.out_scale[index]) * rate_gain)
        # The fast pair k and slow pair k share the output weight of the pair layout: W_k = G_D/(K·L_k).
        lag_check = torch.tensor([lag_steps(float(d)) for d in slow_decay])
        path.w_out[index] = torch.cat([gain / (half * lag_check), gain / (half * lag_check)])


@torch.no_grad()
def tie_derivative_dc(net: SpikingRateController) -> None:
    """Project the D pathway onto the set where its fast − slow difference has no DC response.

    With the fast pairs relays (δi = 0, w = θ0: each encoder spike fires its neuron) and every neuron
    integrating (δv = 1, firing at its current's rate), pair k's mean readout for a constant input is
    W_k·β_k·w_k/(1 − δ_k) per unit of x (rate difference ∝ β, current gain w/(1 − δi)). So the DC response
    cancels pair by pair when, for the slow pair s = G + k::

        w_s = W_k·β_k·θ0 · (1 − δ_s)/(W_s·β_s)          (δ_s: the slow pair's mean current decay)

    and both pairs see the same encoding (α_s = α_k, β_s = β_k: with separate offsets, one group gets a
    dead zone and the other a baseline, which no weight can cancel).

    Training moves the two groups' encoders, decays and weights independently and so breaks what
    ``init_from_pid`` starts from (after 40 steps on 2–10 Hz: fast α −0.06, slow α +0.06, a D term of
    −4500 for a constant 80 deg/s input). This projection (encoders averaged per partner pair, relays and
    δv restored, slow input weights set) is applied after every optimiser step. The slow decays, the
    shared encoders, the output weights, τ and the gain stay free."""
    path = net.pathways["d"]
    half = path.n_pairs // 2
    for name in ("enc_offset", "enc_slope"):  # the two groups must see the same encoded input
        values = getattr(path, name)
        shared = 0.5 * (values[:, :half] + values[:, half : 2 * half])
        values[:, :half] = shared
        values[:, half : 2 * half] = shared
    path.decay_i[:, : 2 * half] = 0.0
    path.decay_v.fill_(1.0)
    path.w_in[:, :half] = path.theta0[:, 0 : 2 * half : 2]
    decay = path.decay_i.reshape(path.n_sets, path.n_pairs, 2).mean(dim=-1).clamp(max=0.999)
    gain = path.w_out * path.enc_slope
    fast, slow = slice(0, half), slice(half, 2 * half)
    fast_dc = gain[:, fast] * path.w_in[:, fast]
    safe = gain[:, slow].clamp(min=1e-9)
    path.w_in[:, slow] = (fast_dc * (1.0 - decay[:, slow]) / safe).clamp(min=0.0)


def train_derivative(
    net: SpikingRateController,
    band: tuple[float, float],
    config: DerivativeConfig,
    progress: Callable[[str], None] | None = None,
    name: str = "",
    dc_tie: bool = False,
) -> list[float]:
    """BPTT of the D pathway on sines in ``band`` (module docstring); returns the loss of every step."""
    kd = DEFAULT_RATE_GAINS["roll"].kd
    generator = torch.Generator().manual_seed(config.seed + 7)
    noise = torch.Generator().manual_seed(config.seed + 8)
    params = [p for p in net.pathways["d"].parameters() if p.requires_grad]
    groups = [
        {
            "params": [p],
            "lr": config.lr * (float(p.detach().abs().mean()) if n in ("w_out", "input_scale") else 1.0),
        }
        for n, p in net.pathways["d"].named_parameters()
        if p.requires_grad
    ]
    optimizer = torch.optim.Adam(groups, lr=config.lr)
    steps = config.warmup_steps + config.window_steps
    lo, hi = band
    unit_scale = torch.ones(1, 1)
    losses = []
    for step in range(config.train_steps):
        freq = lo + (hi - lo) * torch.rand(config.batch, generator=generator)
        phase = 2.0 * math.pi * torch.rand(config.batch, generator=generator)
        error, slope = sines(freq, phase, steps, config.amplitude)
        zeros = torch.zeros_like(error).unsqueeze(-1)
        out, _ = net(error.unsqueeze(-1), zeros, generator=noise)
        scored = slice(config.warmup_steps, None)
        # Each sine normalised by its own derivative's RMS, k_d·A·2πf/√2, as the sweep's MSE is.
        per_sine = (kd * config.amplitude * 2.0 * math.pi * freq / math.sqrt(2.0)).view(1, -1, 1, 1)
        pred = out[scored, :, :, 2:3] / per_sine
        target = (kd * slope[scored]).unsqueeze(-1).unsqueeze(-1) / per_sine
        parts = control_loss(pred, target, unit_scale, range_penalty(net), LossWeights())
        optimizer.zero_grad()
        parts.total.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        optimizer.step()
        project_hard_ranges(net)
        if dc_tie:
            tie_derivative_dc(net)
        losses.append(float(parts.total.detach()))
        if progress is not None:
            progress(f"derivative {name}: step {step + 1}/{config.train_steps} loss {losses[-1]:.4f}")
    return losses


@torch.no_grad()
def evaluate_d(net: SpikingRateController, config: DerivativeConfig, freqs_hz=EVAL_FREQS_HZ) -> dict:
    """Per frequency: normalised MSE and 1 − ρ of the D term against k_d·de/dt, plus one response per
    frequency (the first phase, one second) for the plot's insets."""
    kd = DEFAULT_RATE_GAINS["roll"].kd
    freqs = torch.tensor(freqs_hz, dtype=torch.float32).repeat_interleave(config.phases)
    phase = torch.linspace(0.0, 2.0 * math.pi, config.phases + 1)[:-1].repeat(len(freqs_hz))
    steps = config.warmup_steps + config.eval_steps
    error, slope = sines(freqs, phase, steps, config.amplitude)
    noise = torch.Generator().manual_seed(config.seed + 1000)
    out, _ = net(error.unsqueeze(-1), torch.zeros_like(error).unsqueeze(-1), generator=noise)
    pred = out[config.warmup_steps :, :, 0, 2].double().numpy()
    target = (kd * slope[config.warmup_steps :]).double().numpy()
    mse, pearson_loss, responses = [], [], []
    for k in range(len(freqs_hz)):
        cols = slice(k * config.phases, (k + 1) * config.phases)
        p, t = pred[:, cols], target[:, cols]
        mse.append(float(np.mean((p - t) ** 2) / np.var(t)))
        pc, tc = p - p.mean(axis=0), t - t.mean(axis=0)
        rho = float((pc * tc).sum() / math.sqrt((pc * pc).sum() * (tc * tc).sum()))
        pearson_loss.append(1.0 - rho)
        window = min(int(RATE_HZ), pred.shape[0])
        responses.append({"prediction": p[:window, 0].tolist(), "target": t[:window, 0].tolist()})
    constant = torch.full((steps, 2), config.amplitude)
    out, _ = net(constant.unsqueeze(-1), torch.zeros_like(constant).unsqueeze(-1), generator=noise)
    dc_leak = float(out[steps // 2 :, :, 0, 2].mean())  # the second half: after the step's transient
    return {
        "freq_hz": list(freqs_hz),
        "mse": mse,
        "pearson_loss": pearson_loss,
        "dc_leak": dc_leak,
        "responses": responses,
    }


def band_summary(sweep: dict, band: tuple[float, float]) -> dict:
    """Mean MSE, mean 1 − ρ and the MSE's max/min ratio (flatness: 1 is flat) over the sweep's
    frequencies inside ``band``."""
    inside = [k for k, f in enumerate(sweep["freq_hz"]) if band[0] <= f <= band[1]]
    mse = [sweep["mse"][k] for k in inside]
    rho = [sweep["pearson_loss"][k] for k in inside]
    return {
        "mse_mean": float(np.mean(mse)),
        "pearson_loss_mean": float(np.mean(rho)),
        "mse_max_over_min": float(max(mse) / min(mse)),
    }


def run_derivative_experiment(
    config: DerivativeConfig = DerivativeConfig(), progress: Callable[[str], None] | None = None
) -> dict:
    """Train the paper's D pathway on each band and the other variants on 2–10 Hz; sweep all of them.

    Returns ``{"bands": {"5-7": sweep, "2-10": sweep}, "broadband": {"2-10-<variant>": sweep, ...}}``, each
    sweep as ``evaluate_d`` returns it plus the training losses."""
    torch.manual_seed(config.seed)
    result = {"bands": {}, "broadband": {}}
    runs = [("bands", name, "paper", band) for name, band in BANDS.items()]
    runs += [("broadband", f"2-10-{v}", v, BANDS["2-10"]) for v in VARIANTS[1:]]
    for key, name, variant, band in runs:
        net = build_derivative_net(variant, config)
        losses = train_derivative(net, band, config, progress, name, dc_tie=variant.endswith("dctied"))
        sweep = evaluate_d(net, config)
        sweep["band_hz"] = list(band)
        sweep["over_2_10_hz"] = band_summary(sweep, BANDS["2-10"])
        sweep["variant"] = variant
        sweep["train_loss_first"] = losses[0] if losses else None
        sweep["train_loss_last"] = losses[-1] if losses else None
        result[key][name] = sweep
    return result
