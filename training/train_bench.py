"""Training throughput: forward + backward of the rate controller, ours against a plain snnTorch baseline.

    throughput = batch · steps / wall time of (forward over the sequence + backward of a loss on it)

in sequence-steps per second ("one step of one sequence" = one control step of every trained axis).
Both networks are the default size (three axes; P, I: 80 neurons, D: 160 per axis; 960 neurons), both
get the same inputs, both run the CUBA-LIF with the arctan surrogate and an IWTA integral path:

- ours: ``training.snn.modules.SpikingRateController``: every pathway of every axis concatenated on one
  unit axis; encoder, IWTA, LIF and readout sum of the whole window are one autograd node with a
  hand-written backward (``training/snn/fused.py``);
- baseline: the same network written straightforwardly with snnTorch: one ``snntorch.Synaptic`` layer
  (``surrogate.atan()``, subtractive reset, learnable α/β) per axis and pathway (nine), each stepped on
  its own inside the time loop, the IWTA threshold written into the layer's ``threshold`` every step.
  snnTorch resets with the previous step's spike (its semantics); the cost is what is compared.

Each side: one warm-up call, then ``repeats`` timed calls, best kept; the timed calls alternate between
the two sides. Both run with the same torch thread setting (``threads``; ours runs its time loops on one
thread whatever the setting, ``training/snn/fused.py``).

snnTorch is an optional dev dependency (``pip install snntorch==1.0.0``); without it only ours is measured.
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import dataclass

import torch
from torch import nn

from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import SpikingRateController, init_from_pid

UNITS = (80, 80, 160)


@dataclass(frozen=True)
class BenchResult:
    ours_steps_per_s: float
    snntorch_steps_per_s: float | None
    batch: int
    steps: int
    threads: int

    @property
    def ratio(self) -> float | None:
        if self.snntorch_steps_per_s is None:
            return None
        return self.ours_steps_per_s / self.snntorch_steps_per_s

    def to_json(self) -> dict:
        return {
            "ours_steps_per_s": self.ours_steps_per_s,
            "snntorch_steps_per_s": self.snntorch_steps_per_s,
            "ratio": self.ratio,
            "batch": self.batch,
            "steps": self.steps,
            "threads": self.threads,
        }


def snntorch_available() -> bool:
    return importlib.util.find_spec("snntorch") is not None


class SnnTorchBaseline(nn.Module):
    """The default-size network, one snnTorch ``Synaptic`` layer per axis and pathway (module docstring)."""

    def __init__(self, n_axes: int = 3) -> None:
        import snntorch
        from snntorch import surrogate

        super().__init__()
        self.n_axes = n_axes
        self.spike = surrogate.atan()
        layers, params = [], []
        for _ in range(n_axes):
            for n in UNITS:
                layers.append(
                    snntorch.Synaptic(
                        alpha=torch.full((n,), 0.1),
                        beta=torch.full((n,), 0.9),
                        threshold=1.0,
                        spike_grad=surrogate.atan(),
                        learn_alpha=True,
                        learn_beta=True,
                        reset_mechanism="subtract",
                    )
                )
                params.append(
                    nn.ParameterDict(
                        {
                            "offset": nn.Parameter(torch.full((n,), 0.5)),
                            "slope": nn.Parameter(torch.tensor([0.7, -0.7]).repeat(n // 2)),
                            "scale": nn.Parameter(torch.tensor(-0.005)),
                            "w_in": nn.Parameter(torch.full((n,), 0.5)),
                            "w_out": nn.Parameter(torch.full((n,), 0.05)),
                            "tau": nn.Parameter(torch.tensor(0.5)),
                        }
                    )
                )
        self.layers = nn.ModuleList(layers)
        self.params = nn.ModuleList(params)

    def forward(self, setpoint: torch.Tensor, measured: torch.Tensor) -> torch.Tensor:
        """[T, B, A] in, terms [T, B, A, 3] out."""
        steps, batch, _ = setpoint.shape
        error = setpoint - measured
        states = []
        for layer, n in zip(self.layers, UNITS * self.n_axes, strict=True):
            syn, mem = layer.init_synaptic()
            states.append([syn, mem, torch.zeros(batch, n), torch.zeros(batch)])
        outputs = []
        for t in range(steps):
            terms = []
            for index, (layer, p) in enumerate(zip(self.layers, self.params, strict=True)):
                axis, pathway = divmod(index, 3)
                syn, mem, counter, y = states[index]
                x = (error[t, :, axis] * p["scale"]).unsqueeze(-1)
                uniform = torch.rand(batch, len(p["offset"]))
                enc = self.spike(p["slope"] * x + p["offset"] - uniform)
                if pathway == 1:  # IWTA: both units of a pair drive both neurons; the counter adapts θ
                    partner = enc.reshape(batch, -1, 2).flip(-1).reshape(batch, -1)
                    current = (enc + partner) * p["w_in"]
                    counter = torch.clamp(counter - enc + partner, -100.0, 100.0)
                    layer.threshold = 1.0 + 0.01 * counter
                else:
                    current = enc * p["w_in"]
                spk, syn, mem = layer(current, syn, mem)
                y = p["tau"] * y + (1 - p["tau"]) * (spk @ p["w_out"])
                states[index] = [syn, mem, counter, y]
                terms.append(y)
            outputs.append(torch.stack(terms, dim=-1).reshape(batch, self.n_axes, 3))
        return torch.stack(outputs)


def _inputs(steps: int, batch: int, n_axes: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    setpoint = torch.cumsum(torch.randn(steps, batch, n_axes, generator=generator), dim=0)
    measured = setpoint + 30.0 * torch.randn(steps, batch, n_axes, generator=generator)
    return setpoint, measured


def _best_times(runs: list, repeats: int) -> list[float]:
    """Best wall time of each of ``runs`` over ``repeats`` rounds, after one warm-up call each.

    The rounds interleave the runs (a, b, a, b, ...), so a change in the machine's load (it is shared)
    hits both sides alike instead of whichever happened to be measured second."""
    for run in runs:
        run()
    best = [float("inf")] * len(runs)
    for _ in range(repeats):
        for index, run in enumerate(runs):
            start = time.perf_counter()
            run()
            best[index] = min(best[index], time.perf_counter() - start)
    return best


def ours_run(steps: int = 500, batch: int = 32, seed: int = 0):
    """One forward + backward of ours on fixed inputs, as a closure."""
    model = SpikingRateController(stratified_draws=True)
    init_from_pid(model, DEFAULT_RATE_GAINS, seed=seed, quiet_encoders=("p", "d"))
    setpoint, measured = _inputs(steps, batch, len(model.axes), seed)
    generator = torch.Generator().manual_seed(seed)

    def run() -> None:
        model.zero_grad(set_to_none=True)
        terms, _ = model(setpoint, measured, generator=generator)
        (terms / 1000.0).pow(2).mean().backward()

    return run


def snntorch_run(steps: int = 500, batch: int = 32, seed: int = 0):
    """One forward + backward of the snnTorch baseline on the same inputs, as a closure."""
    torch.manual_seed(seed)
    model = SnnTorchBaseline()
    setpoint, measured = _inputs(steps, batch, model.n_axes, seed)

    def run() -> None:
        model.zero_grad(set_to_none=True)
        model(setpoint, measured).pow(2).mean().backward()

    return run


def bench_train(
    steps: int = 500, batch: int = 32, repeats: int = 2, threads: int | None = None
) -> BenchResult:
    """Both throughputs (the baseline only when snnTorch is installed), with torch's intra-op thread count
    set to ``threads`` for both (None: torch's default, the number of cores)."""
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        runs = [ours_run(steps, batch)]
        if snntorch_available():
            runs.append(snntorch_run(steps, batch))
        rates = [steps * batch / t for t in _best_times(runs, repeats)]
        theirs = rates[1] if len(rates) > 1 else None
        return BenchResult(rates[0], theirs, batch, steps, torch.get_num_threads())
    finally:
        torch.set_num_threads(previous)
