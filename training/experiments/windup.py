"""Windup: the integral term on a saturating input, the SNN's IWTA pathway against the rate PID.

Input (roll, deg/s of rate error)::

    e(t) = +E for 0 ≤ t < T₁,  −E for T₁ ≤ t < T₁ + T₂           (setpoint e, measured 0)

The PID's integral winds up to iLimit after iLimit/E seconds and stays clamped: I = ki·iLimit. The IWTA
pathway's counters stop at their bound B = θ0/k (``docs/network.md`` step 2), so its I term saturates too,
at a level set by its output weights; ``init_from_pid`` ties that level to ki·iLimit with
``param_table.integral_saturation`` (which counts the losing neuron's rate at the bound), and the
saturation penalty keeps a trained model within 5 % of the same quantity.

Every model runs through the deployed reference inference (``ResolvedModel.run_open_loop``). Reported
per model::

    plateau          mean I over the last ``plateau_s`` seconds of the positive phase (command units)
    plateau_ratio    plateau / (ki·iLimit)
    recovery_s       time from the sign change until I first crosses zero
    recovery_ratio   recovery_s / the PID's recovery_s

and for the networks the check of the formula: ``predicted_plateau`` (``integral_saturation`` of the
model's parameters at the input's magnitude) and ``plateau_over_predicted``.

Models: ``pid`` (the firmware's rate PID), ``snn_tied`` (the project's network as ``init_from_pid``
leaves it), and optionally the authors' flown network (``tinysnn:.../model_v2.pt``), whose saturation is
untied.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from training.models import ResolvedModel, resolve_model
from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import integral_saturation

RATE_HZ = 500.0


def saturating_input(magnitude: float, positive_s: float, negative_s: float) -> np.ndarray:
    """Roll error [T] (deg/s): +magnitude, then −magnitude (module docstring)."""
    n_pos, n_neg = int(round(positive_s * RATE_HZ)), int(round(negative_s * RATE_HZ))
    return np.concatenate([np.full(n_pos, magnitude), np.full(n_neg, -magnitude)]).astype(np.float32)


def tied_network(seed: int = 1) -> SpikingRateController:
    """The project's network for roll, initialised from the rate PID (saturation tied by the formula)."""
    net = SpikingRateController(axes=(0,))
    init_from_pid(net, DEFAULT_RATE_GAINS, seed=seed, quiet_encoders=("p", "d"))
    return net


def predicted_plateau(model: ResolvedModel, magnitude: float) -> float:
    """The roll I term's saturation level by ``param_table.integral_saturation`` (command units)."""
    net = SpikingRateController.from_params(model.params)
    return float(integral_saturation(net, magnitude)[0].detach())


def integral_term(model: ResolvedModel, error: np.ndarray) -> np.ndarray:
    """The roll I term [T] of ``model`` for the roll error ``error`` (setpoint = error, measured 0)."""
    setpoint = np.zeros((len(error), 3), dtype=np.float32)
    setpoint[:, 0] = error
    return model.run_open_loop(setpoint, np.zeros_like(setpoint))[:, 0, 1].astype(np.float64)


def windup_metrics(i_term: np.ndarray, flip_index: int, limit: float, plateau_s: float) -> dict:
    """Plateau and recovery (module docstring) of one I trace; ``limit`` = the PID's ki·iLimit."""
    plateau = float(i_term[flip_index - int(plateau_s * RATE_HZ) : flip_index].mean())
    after = i_term[flip_index:]
    crossed = np.flatnonzero(np.sign(after) != np.sign(plateau))
    recovery = float(crossed[0] / RATE_HZ) if crossed.size else None
    return {"plateau": plateau, "plateau_ratio": plateau / limit, "recovery_s": recovery}


def run_windup_experiment(
    magnitude: float = 100.0,
    positive_s: float = 3.0,
    negative_s: float = 4.0,
    plateau_s: float = 0.5,
    tinysnn: str | Path | None = None,
    seed: int = 1,
    extra_models: Sequence[str] = (),
) -> tuple[dict, dict]:
    """Run ``pid``, ``snn_tied``, (when ``tinysnn`` names an existing file) ``tinysnn``, and every model
    spec in ``extra_models`` (``training.models.resolve_model``: a trained model's windup, keyed by spec).

    Returns (metrics per model, traces: ``time_s``, ``error`` and the I term per model)."""
    error = saturating_input(magnitude, positive_s, negative_s)
    flip = int(round(positive_s * RATE_HZ))
    gains = DEFAULT_RATE_GAINS["roll"]
    limit = gains.ki * gains.i_limit
    tied = ResolvedModel(
        "snn", "snn_tied", "init_from_pid", params=tied_network(seed).to_params(rng_seed=seed)
    )
    models = {"pid": resolve_model("pid"), "snn_tied": tied}
    if tinysnn is not None and Path(tinysnn).is_file():
        models["tinysnn"] = resolve_model(f"tinysnn:{tinysnn}")
    for spec in extra_models:
        models[spec] = resolve_model(spec)
    traces = {"time_s": (np.arange(len(error)) / RATE_HZ).tolist(), "error": error.tolist()}
    metrics = {"pid_limit": limit, "input_deg_s": magnitude}
    for name, model in models.items():
        i_term = integral_term(model, error)
        traces[name] = i_term.tolist()
        metrics[name] = windup_metrics(i_term, flip, limit, plateau_s)
    for name, model in models.items():
        if model.params is not None:
            predicted = predicted_plateau(model, magnitude)
            metrics[name]["predicted_plateau"] = predicted
            metrics[name]["plateau_over_predicted"] = metrics[name]["plateau"] / predicted
    pid_recovery = metrics["pid"]["recovery_s"]
    for name in models:
        rec = metrics[name]["recovery_s"]
        metrics[name]["recovery_ratio"] = rec / pid_recovery if rec is not None and pid_recovery else None
    return metrics, traces
