"""``groundstation experiment``: the paper's analyses, reproducible (``docs/experiments.md``).

    groundstation experiment integrator [--json] [--plot FILE.png] [--train-steps N] [--runs N] [--seed N]
    groundstation experiment derivative [--json] [--plot FILE.png] [--train-steps N] [--seed N]
    groundstation experiment windup     [--json] [--plot FILE.png] [--tinysnn PATH]

Progress goes to stderr; the figures (a table, or JSON with ``--json``) to stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from neurocf_common.errors import UserFacingError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "experiment", help="reproduce the paper's analyses (integrator, derivative, windup)"
    )
    commands = parser.add_subparsers(title="experiments", metavar="EXPERIMENT", required=True)

    def common(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("--json", action="store_true", help="print the results as JSON")
        sub.add_argument("--plot", metavar="FILE.png", help="write the figure to FILE.png")
        sub.add_argument("--seed", type=int, default=1, help="seed of every random choice (default 1)")

    integ = commands.add_parser("integrator", help="PD / recurrent / IWTA integral on a double integrator")
    common(integ)
    integ.add_argument("--train-steps", type=int, metavar="N", help="BPTT steps per controller (default 12)")
    integ.add_argument("--runs", type=int, metavar="N", help="encoder-noise seeds per controller (default 4)")
    integ.add_argument(
        "--loop-gain",
        type=float,
        metavar="L",
        help="the recurrent group's initial mean-field loop gain (default 1; above 1 it runs away)",
    )
    integ.set_defaults(handler=_integrator)

    deriv = commands.add_parser(
        "derivative", help="derivative pathway trained on 5-7 and 2-10 Hz, 1-15 Hz sweep"
    )
    common(deriv)
    deriv.add_argument("--train-steps", type=int, metavar="N", help="BPTT steps per model (default 40)")
    deriv.set_defaults(handler=_derivative)

    windup = commands.add_parser("windup", help="integral saturation and recovery: SNN against the PID")
    common(windup)
    windup.add_argument(
        "--tinysnn", metavar="PATH", help="the authors' model_v2.pt (default: the shared data)"
    )
    windup.add_argument(
        "--model",
        action="append",
        default=[],
        metavar="MODEL",
        help="also run this model (a model directory, .snnw, pid:..., tinysnn:...); repeatable",
    )
    windup.set_defaults(handler=_windup)


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _check_plot(path: str | None) -> Path | None:
    if path is None:
        return None
    plot = Path(path)
    if plot.suffix.lower() != ".png":
        raise UserFacingError(f"--plot {path}: the figure is written as PNG; name a .png file")
    if not plot.parent.is_dir():
        raise UserFacingError(f"--plot {path}: the directory {plot.parent} does not exist")
    return plot


def _positive(name: str, value: int | None) -> None:
    if value is not None and value < 1:
        raise UserFacingError(f"{name} must be at least 1, got {value}")


def _integrator(args: argparse.Namespace) -> int:
    from training.experiments.integrator import (
        IntegratorConfig,
        conventional_references,
        run_integrator_experiment,
    )
    from training.experiments.plots import plot_integrator

    plot = _check_plot(args.plot)
    _positive("--runs", args.runs)
    if args.train_steps is not None and args.train_steps < 0:
        raise UserFacingError(f"--train-steps must be 0 or more, got {args.train_steps}")
    config = IntegratorConfig(seed=args.seed)
    if args.train_steps is not None:
        config = replace(config, train_steps=args.train_steps)
    if args.runs is not None:
        config = replace(config, runs=args.runs)
    if args.loop_gain is not None:
        if not 0.0 < args.loop_gain <= 1.5:
            raise UserFacingError(f"--loop-gain must be in (0, 1.5], got {args.loop_gain}")
        config = replace(config, loop_gain=args.loop_gain)
    started = time.monotonic()
    summary, traces = run_integrator_experiment(config, progress=_progress)
    _progress(f"integrator: {time.monotonic() - started:.1f} s")
    if plot is not None:
        plot_integrator(traces, summary, plot, conventional_references(config))
        _progress(f"wrote {plot}")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{'controller':12} {'e_ss':>10} {'settling_s':>11}   (mean of the last {config.tail_s:g} s)")
        for kind, row in summary.items():
            settle = "never" if row["settling_s"] is None else f"{row['settling_s']:.2f}"
            print(f"{kind:12} {row['e_ss']:+10.5f} {settle:>11}")
    return 0


def _derivative(args: argparse.Namespace) -> int:
    from training.experiments.derivative import DerivativeConfig, run_derivative_experiment
    from training.experiments.plots import plot_derivative

    plot = _check_plot(args.plot)
    if args.train_steps is not None and args.train_steps < 0:
        raise UserFacingError(f"--train-steps must be 0 or more, got {args.train_steps}")
    config = DerivativeConfig(seed=args.seed)
    if args.train_steps is not None:
        config = replace(config, train_steps=args.train_steps)
    started = time.monotonic()
    result = run_derivative_experiment(config, progress=_progress)
    _progress(f"derivative: {time.monotonic() - started:.1f} s")
    if plot is not None:
        plot_derivative(result, plot)
        _progress(f"wrote {plot}")
    lean = {
        key: {name: {k: v for k, v in sweep.items() if k != "responses"} for name, sweep in group.items()}
        for key, group in result.items()
    }
    if args.json:
        print(json.dumps(lean, indent=2))
        return 0
    for key, group in lean.items():
        for name, sweep in group.items():
            lo, hi = sweep["band_hz"]
            print(f"{key} {name} (trained {lo:g}-{hi:g} Hz, {sweep['variant']})")
            print("  f (Hz)   " + " ".join(f"{f:6.0f}" for f in sweep["freq_hz"]))
            print("  MSE      " + " ".join(f"{v:6.3f}" for v in sweep["mse"]))
            print("  1 - rho  " + " ".join(f"{v:6.3f}" for v in sweep["pearson_loss"]))
    return 0


def _default_tinysnn() -> Path:
    shared = os.environ.get("NEURO_CF_SHARED_DATA")
    base = Path(shared) if shared else Path(__file__).resolve().parents[3] / "shared" / "data"
    return base / "tinysnn" / "model_v2.pt"


def _windup(args: argparse.Namespace) -> int:
    from training.experiments.plots import plot_windup
    from training.experiments.windup import run_windup_experiment

    plot = _check_plot(args.plot)
    tinysnn = Path(args.tinysnn) if args.tinysnn else _default_tinysnn()
    if args.tinysnn and not tinysnn.is_file():
        raise UserFacingError(f"--tinysnn {args.tinysnn}: no such file")
    if not tinysnn.is_file():
        _progress(f"windup: {tinysnn} not found; running without the authors' network")
    metrics, traces = run_windup_experiment(
        tinysnn=tinysnn if tinysnn.is_file() else None, seed=args.seed, extra_models=args.model
    )
    if plot is not None:
        plot_windup(metrics, traces, plot)
        _progress(f"wrote {plot}")
    if args.json:
        print(json.dumps(metrics, indent=2))
        return 0
    print(f"PID limit ki·iLimit = {metrics['pid_limit']:g}; input ±{metrics['input_deg_s']:g} deg/s")
    print(f"{'model':14} {'plateau':>10} {'× limit':>8} {'recovery_s':>11} {'× PID':>6} {'÷ formula':>10}")
    for name, row in metrics.items():
        if not isinstance(row, dict):
            continue
        rec = "never" if row["recovery_s"] is None else f"{row['recovery_s']:.3f}"
        ratio = "-" if row["recovery_ratio"] is None else f"{row['recovery_ratio']:.2f}"
        check = f"{row['plateau_over_predicted']:.3f}" if "plateau_over_predicted" in row else "-"
        plateau = f"{row['plateau']:10.0f} {row['plateau_ratio']:8.2f}"
        print(f"{name:14} {plateau} {rec:>11} {ratio:>6} {check:>10}")
    return 0
