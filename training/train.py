"""BPTT training of the spiking rate controller against the stock PID's P, I and D terms.

Per optimiser step: a batch of windows from the training flights (``windows.py``): either the next window
of each of B streams over whole flights with the state carried (``batching: streams``), or random windows
each with a warm-up run without gradient from a zero state (``batching: windows``). J (``loss.py``) over
the scored steps is back-propagated through time, the gradient norm is clipped, Adam steps with the LR of
the schedule, and the hard parameter ranges are projected (``snn/param_table.py``).

After each epoch every validation flight (held out **by flight**) runs from lift-off to the end of its
scoring window with a fixed random stream, and J is computed on its scored part. The best epoch's
parameters are kept; training stops early after ``patience`` epochs without improvement; Ctrl-C stops
cleanly, and the best parameters are still written.

Reproducible: the same data, config and code give the same weights, bit for bit, whatever the machine's
load and its core count, on one torch build and CPU instruction set (both recorded): every draw comes
from a generator seeded from ``seed`` (the flight split, the streams or windows, the encoder uniforms,
the initial jitter; no global RNG of torch, numpy or Python is used), the flights keep the order they were
given in (a directory's entries sorted by name), torch runs ``threads`` intra-op threads during training
whatever the process's default (restored afterwards), the fused node runs its loops on one thread
(``snn/fused.py``), deterministic algorithms are on, and nothing depends on time (early stopping counts
epochs). The seed, the config, the code version (``training.provenance``) and the sha256 of every data
file are stored in ``model.json``, which holds no wall-clock figure.

Learning-rate schedules, with f the fraction of the optimiser steps done: ``constant`` 1; ``cosine``
m + (1 − m)·(1 + cos πf)/2; ``step`` halves at f = 1/3 and 2/3; m = ``lr_min_fraction``.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import io
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressCallback, ProgressEvent, eta_seconds, ignore_progress
from training.config import TrainConfig
from training.data.flight import load_flight, require_training_grade
from training.data.segments import flight_window
from training.loss import LossWeights, control_loss, weighted_penalty
from training.metrics import band_limit
from training.pid import DEFAULT_RATE_GAINS
from training.snn.modules import ControllerState, SpikingRateController, axis_indices, init_from_pid
from training.snn.param_table import (
    integral_saturation,
    pid_integral_limits,
    project_hard_ranges,
    range_penalty,
    saturation_penalty,
)
from training.snn.params import AXES, TERMS, InputKind, RngKind
from training.windows import FlightSeries, StreamSampler, WindowSampler, flight_series, split_by_flight

TASK = "train"


@dataclass
class TrainingData:
    """Flights ready for training, plus what was refused and why, and the hashes of the files."""

    flights: list[FlightSeries]
    skipped: list[dict] = field(default_factory=list)
    files: list[dict] = field(default_factory=list)


def _sha256_tree(path: Path) -> str:
    """sha256 of a file, or of a dataset directory's files (names and contents, in sorted order)."""
    digest = hashlib.sha256()
    if path.is_file():
        digest.update(path.read_bytes())
        return digest.hexdigest()
    for item in sorted(p for p in path.rglob("*") if p.is_file()):
        digest.update(item.relative_to(path).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(item.read_bytes()).digest())
    return digest.hexdigest()


def _expand(paths: Sequence[str | Path]) -> list[tuple[Path, bool]]:
    """(path, explicit) for each flight: a directory that is not a dataset lists its entries."""
    found = []
    for raw in paths:
        path = Path(raw)
        if not path.exists() and not path.is_symlink():
            raise UserFacingError(f"{path}: no such file or directory")
        if path.is_dir() and not (path / "manifest.json").is_file():
            entries = sorted(p for p in path.iterdir() if not p.name.startswith("."))
            if not entries:
                raise UserFacingError(f"{path}: the directory holds no flights")
            found.extend((p, False) for p in entries)
        else:
            found.append((path, True))
    return found


def load_training_data(paths: Sequence[str | Path], axes: tuple[int, ...]) -> TrainingData:
    """Load every flight under ``paths``. Data that is not training grade is refused (an error); inside a
    directory, an empty file or a flight without a usable window is skipped and listed with the reason."""
    data = TrainingData([])
    for path, explicit in _expand(paths):
        if not explicit and path.is_file() and not path.is_symlink() and path.stat().st_size == 0:
            data.skipped.append({"file": f"{path.parent.name}/{path.name}", "reason": "empty file"})
            continue
        flight = load_flight(path)
        require_training_grade(flight)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the reason is kept in ``skipped`` instead
            window = flight_window(flight)
        if window.skipped_reason and not explicit:
            data.skipped.append({"file": f"{path.parent.name}/{path.name}", "reason": window.skipped_reason})
            continue
        data.flights.append(flight_series(flight, axes, window))
        data.files.append({"file": path.name, "name": flight.name, "sha256": _sha256_tree(path)})
    return data


def target_scales(flights: Sequence[FlightSeries]) -> np.ndarray:
    """[A, 3] standard deviation of each PID term over the scored samples of ``flights`` (floor 1.0)."""
    stacked = np.concatenate([f.target[f.score_start : f.score_stop] for f in flights], axis=0)
    return np.maximum(stacked.astype(np.float64).std(axis=0), 1.0).astype(np.float32)


def sum_scales(flights: Sequence[FlightSeries]) -> np.ndarray:
    """[A] standard deviation of the target's P + I + D over the scored samples of ``flights`` (floor 1.0)."""
    stacked = np.concatenate([f.target[f.score_start : f.score_stop] for f in flights], axis=0)
    return np.maximum(stacked.astype(np.float64).sum(axis=2).std(axis=0), 1.0).astype(np.float32)


def resolve_device(name: str) -> torch.device:
    """``cpu``, ``cuda`` (refused when absent) or ``auto`` (CUDA when available)."""
    if name == "cuda" and not torch.cuda.is_available():
        raise UserFacingError("device: cuda was asked for but torch sees no CUDA device; use cpu or auto")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def lr_factor(schedule: str, fraction: float, min_fraction: float) -> float:
    """The LR multiplier at ``fraction`` of the run (module docstring)."""
    if schedule == "cosine":
        return min_fraction + (1.0 - min_fraction) * 0.5 * (1.0 + math.cos(math.pi * fraction))
    if schedule == "step":
        return 0.25 if fraction >= 2 / 3 else 0.5 if fraction >= 1 / 3 else 1.0
    return 1.0


RELATIVE_LR = ("input_scale", "thresh_add", "w_out")


def parameter_groups(model: SpikingRateController) -> list[dict]:
    """Adam groups, one per trained tensor. Adam moves every value by about the LR per step whatever its
    size, so the tensors whose values are small by nature (input scales ~0.005, threshold increments
    ~0.005, output weights ~0.05) get the LR times their initial mean magnitude: a relative step."""
    groups = []
    for term in TERMS:
        for name, param in model.pathways[term].named_parameters():
            if not param.requires_grad:
                continue
            magnitude = float(param.detach().abs().mean()) if name in RELATIVE_LR else 1.0
            groups.append(
                {"params": [param], "lr_scale": magnitude if magnitude > 0 else 1.0, "name": f"{term}.{name}"}
            )
    return groups


def build_model(config: TrainConfig) -> SpikingRateController:
    axes = axis_indices(config.axes if isinstance(config.axes, str) else list(config.axes))
    kinds = tuple(InputKind[config.input_kind[t].upper()] for t in TERMS)
    model = SpikingRateController(
        axes=axes,
        groups=config.groups,
        input_kind=kinds,
        surrogate_alpha=config.surrogate_alpha,
        detach_reset=config.detach_reset,
        train_thresholds=config.train_thresholds,
        stratified_draws=config.rng_kind == "ctrhash32s",
    )
    init_from_pid(
        model,
        DEFAULT_RATE_GAINS,
        seed=config.seed,
        jitter=config.init_jitter,
        quiet_encoders=config.quiet_encoders,
    )
    fix_readout_taus(model, config.readout_tau)
    return model


def fix_readout_taus(model: SpikingRateController, taus) -> None:
    """Set the readout τ of the named pathways (every parameter set) and take it out of training."""
    with torch.no_grad():
        for term, tau in taus.items():
            model.pathways[term].tau.fill_(float(tau))
            model.pathways[term].tau.requires_grad_(False)


def band_limited_d_targets(flights: Sequence[FlightSeries], cutoff_hz: float, rate_hz: float = 500.0):
    """The flights with their D target low-passed at ``cutoff_hz`` (zero phase); unchanged when 0."""
    if cutoff_hz <= 0:
        return list(flights)
    limited = []
    for flight in flights:
        target = flight.target.copy()
        target[:, :, 2] = np.stack(
            [band_limit(target[:, a, 2], rate_hz, cutoff_hz) for a in range(target.shape[1])], axis=1
        ).astype(np.float32)
        limited.append(dataclasses.replace(flight, target=target))
    return limited


class WindowBatches:
    """Random windows, each with its own warm-up from a zero state (``windows.WindowSampler``)."""

    def __init__(self, sampler: WindowSampler, batch_size: int, generator: torch.Generator) -> None:
        self.sampler, self.batch_size, self.generator = sampler, batch_size, generator

    def describe(self) -> str:
        return f"random windows ({len(self.sampler)} candidates)"

    def next(self, model, noise: torch.Generator, device) -> tuple[torch.Tensor, torch.Tensor]:
        """(prediction, target) [L, B, A, 3] of one batch, the prediction with its graph."""
        batch = self.sampler.sample(self.batch_size, self.generator).to(device)
        with torch.no_grad():
            _, state = model(batch.warm_setpoint, batch.warm_measured, generator=noise)
        terms, _ = model(batch.setpoint, batch.measured, state.detach(), generator=noise)
        return terms, batch.target


class StreamBatches:
    """Consecutive windows of whole flights, the state carried (``windows.StreamSampler``)."""

    def __init__(self, sampler: StreamSampler) -> None:
        self.sampler, self.state = sampler, None

    def describe(self) -> str:
        return f"{len(self.sampler.slots)} streams over whole flights"

    def next(self, model, noise: torch.Generator, device) -> tuple[torch.Tensor, torch.Tensor]:
        """(prediction, target) [M, 1, A, 3] over the scored steps of the next windows that have any;
        windows without a scored step (after lift-off, before the scoring window) run without gradient."""
        while True:
            batch = self.sampler.next_batch().to(device)
            if self.state is None:
                self.state = model.initial_state(batch.setpoint.shape[1])
            keep = (~batch.restarted).float().view(-1, 1, 1)
            state = ControllerState(*(x * keep for x in self.state))
            if not bool(batch.scored.any()):
                with torch.no_grad():
                    _, self.state = model(batch.setpoint, batch.measured, state, generator=noise)
                continue
            terms, new_state = model(batch.setpoint, batch.measured, state, generator=noise)
            self.state = new_state.detach()
            return terms[batch.scored].unsqueeze(1), batch.target[batch.scored].unsqueeze(1)


@dataclass
class TrainResult:
    model: SpikingRateController  # holds the best parameters
    target_scale: np.ndarray  # [A, 3]
    sum_scale: np.ndarray  # [A]
    best_epoch: int
    best_val: dict
    history: list[dict]
    stopped_because: str
    cancelled: bool
    wall_s: float
    train_names: list[str]
    val_names: list[str]


def _rho_table(rho: torch.Tensor) -> list[list[float | None]]:
    return [[None if math.isnan(v) else round(v, 6) for v in row] for row in rho.tolist()]


def evaluate(
    model: SpikingRateController,
    flights: Sequence[FlightSeries],
    scale: torch.Tensor,
    config: TrainConfig,
    penalty: torch.Tensor,
    weights: LossWeights,
    sum_scale: torch.Tensor | None = None,
) -> dict:
    """J and its parts on each flight's scored window (run from lift-off, fixed uniforms); their means."""
    per_flight = []
    with torch.no_grad():
        for index, f in enumerate(flights):
            stop = f.score_stop
            if config.val_max_steps:
                stop = min(stop, f.score_start + config.val_max_steps)
            span = slice(f.run_start, stop)
            device = model.unit_pathway.device
            sp = torch.from_numpy(f.setpoint[span]).unsqueeze(1).to(device)
            me = torch.from_numpy(f.measured[span]).unsqueeze(1).to(device)
            generator = torch.Generator(device=device).manual_seed(config.seed * 1000 + 7 + index)
            terms, _ = model(sp, me, generator=generator)
            scored = slice(f.score_start - f.run_start, stop - f.run_start)
            target = torch.from_numpy(f.target[f.score_start : stop]).unsqueeze(1).to(device)
            parts = control_loss(terms[scored], target, scale, penalty, weights, sum_scale)
            row = {"flight": f.name, **parts.as_floats(), "rho": _rho_table(parts.rho)}
            if parts.sum_rho is not None:
                row["sum_rho"] = [round(v, 6) for v in parts.sum_rho.tolist()]
            per_flight.append(row)
    keys = ("loss", "mse", "one_minus_rho", "penalty")
    mean = {k: float(np.mean([p[k] for p in per_flight])) for k in keys}
    return {**mean, "flights": per_flight}


def train(
    data: TrainingData,
    config: TrainConfig,
    progress: ProgressCallback = ignore_progress,
    initial: SpikingRateController | None = None,
    cancel: CancelToken | None = None,
) -> TrainResult:
    """Train on ``data`` (see the module docstring); returns the best model and the history. ``cancel``
    (set from any thread or a signal handler) stops after the current step, keeping the best model so far,
    as a KeyboardInterrupt inside the loop does."""
    previous_threads = torch.get_num_threads()
    previous_deterministic = torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(config.threads)
    torch.use_deterministic_algorithms(True)
    try:
        return _train(data, config, progress, initial, cancel or CancelToken())
    finally:
        torch.use_deterministic_algorithms(previous_deterministic)
        torch.set_num_threads(previous_threads)


def _train(data, config, progress, initial, cancel: CancelToken) -> TrainResult:
    started = time.monotonic()
    split_gen = torch.Generator().manual_seed(config.seed)
    train_flights, val_flights = split_by_flight(
        data.flights, config.val_fraction, config.val_flights, split_gen
    )
    train_flights = band_limited_d_targets(train_flights, config.d_target_cutoff_hz)
    val_flights = band_limited_d_targets(val_flights, config.d_target_cutoff_hz)
    device = resolve_device(config.device)
    model = (initial if initial is not None else build_model(config)).to(device)
    scale_np = target_scales(train_flights)
    scale = torch.from_numpy(scale_np).to(device)
    sum_scale_np = sum_scales(train_flights)
    sum_scale = torch.from_numpy(sum_scale_np).to(device)
    weights = LossWeights(
        config.loss_mse, config.loss_corr, config.loss_penalty, config.loss_saturation, config.loss_sum
    )
    limits = pid_integral_limits(model, DEFAULT_RATE_GAINS).to(device)
    groups = parameter_groups(model)
    trainable = [p for g in groups for p in g["params"]]
    optimizer = torch.optim.Adam(groups, lr=config.lr)
    total_steps = config.epochs * config.batches_per_epoch
    window_gen = torch.Generator().manual_seed(config.seed + 1)
    noise_gen = torch.Generator(device=device).manual_seed(config.seed + 2)
    if config.batching == "streams":
        batches = StreamBatches(
            StreamSampler(train_flights, config.window_steps, config.batch_size, window_gen)
        )
    else:
        sampler = WindowSampler(train_flights, config.window_steps, config.warmup_steps, config.window_stride)
        batches = WindowBatches(sampler, config.batch_size, window_gen)

    def current_penalty() -> torch.Tensor:
        return weighted_penalty(
            range_penalty(model), saturation_penalty(model, limits, config.saturation_tolerance), weights
        )

    progress(
        ProgressEvent(
            "started",
            TASK,
            0.0,
            f"{len(train_flights)} training and {len(val_flights)} validation flights, "
            f"{batches.describe()}, {total_steps} steps",
            {"train_flights": [f.name for f in train_flights], "val_flights": [f.name for f in val_flights]},
        )
    )
    with torch.no_grad():
        best_val = evaluate(model, val_flights, scale, config, current_penalty(), weights, sum_scale)
    best_state, best_epoch = copy.deepcopy(model.state_dict()), 0
    history = [{"epoch": 0, "train_loss": None, "val": {k: v for k, v in best_val.items() if k != "flights"}}]
    stopped_because, cancelled, step = "all epochs run", False, 0
    progress(
        ProgressEvent(
            "progress",
            TASK,
            0.0,
            f"epoch 0 (initial): val {best_val['loss']:.4f}",
            {"epoch": 0, "step": 0, "steps": total_steps, "val_loss": best_val["loss"], "train_loss": None},
        )
    )
    try:
        for epoch in range(1, config.epochs + 1):
            epoch_losses = []
            for _ in range(config.batches_per_epoch):
                if cancel.cancelled:  # polled before each step: a cancel costs no further step
                    break
                for group in optimizer.param_groups:
                    factor = lr_factor(config.lr_schedule, step / total_steps, config.lr_min_fraction)
                    group["lr"] = config.lr * factor * group["lr_scale"]
                prediction, target = batches.next(model, noise_gen, device)
                parts = control_loss(prediction, target, scale, current_penalty(), weights, sum_scale)
                optimizer.zero_grad(set_to_none=True)
                parts.total.backward()
                torch.nn.utils.clip_grad_norm_(trainable, config.grad_clip)
                optimizer.step()
                project_hard_ranges(model)
                step += 1
                epoch_losses.append(float(parts.total.detach()))
                fraction = step / total_steps
                progress(
                    ProgressEvent(
                        "progress",
                        TASK,
                        fraction,
                        f"epoch {epoch}/{config.epochs} loss {parts.total:.4f}",
                        {
                            "epoch": epoch,
                            "step": step,
                            "steps": total_steps,
                            **parts.as_floats(),
                            "eta_s": eta_seconds(started, fraction),
                        },
                    )
                )
            if cancel.cancelled:
                cancelled, stopped_because = True, f"{cancel.reason} at step {step}"
                break
            val = evaluate(model, val_flights, scale, config, current_penalty(), weights, sum_scale)
            record = {
                "epoch": epoch,
                "train_loss": float(np.mean(epoch_losses)),
                "val": {k: v for k, v in val.items() if k != "flights"},
            }
            history.append(record)
            improved = val["loss"] < best_val["loss"]
            if improved:
                best_val, best_state, best_epoch = val, copy.deepcopy(model.state_dict()), epoch
            progress(
                ProgressEvent(
                    "progress",
                    TASK,
                    step / total_steps,
                    f"epoch {epoch}: train {record['train_loss']:.4f} val {val['loss']:.4f}"
                    + (" (best)" if improved else ""),
                    {
                        "epoch": epoch,
                        "step": step,
                        "steps": total_steps,
                        "val_loss": val["loss"],
                        "train_loss": record["train_loss"],
                        "eta_s": eta_seconds(started, step / total_steps),
                    },
                )
            )
            if epoch - best_epoch >= config.patience:
                stopped_because = f"early stop: no better validation loss for {config.patience} epochs"
                break
    except KeyboardInterrupt:
        cancelled, stopped_because = True, f"interrupted at step {step}"
    model.load_state_dict(best_state)
    model.cpu()
    result = TrainResult(
        model=model,
        target_scale=scale_np,
        sum_scale=sum_scale_np,
        best_epoch=best_epoch,
        best_val=best_val,
        history=history,
        stopped_because=stopped_because,
        cancelled=cancelled,
        wall_s=time.monotonic() - started,
        train_names=[f.name for f in train_flights],
        val_names=[f.name for f in val_flights],
    )
    kind = "cancelled" if cancelled else "finished"
    progress(
        ProgressEvent(
            kind,
            TASK,
            1.0 if not cancelled else step / total_steps,
            f"{stopped_because}; best epoch {best_epoch}, validation loss {best_val['loss']:.4f}",
            {"best_epoch": best_epoch, "val_loss": best_val["loss"], "wall_s": result.wall_s},
        )
    )
    return result


def training_metadata(result: TrainResult, config: TrainConfig, data_files: list[dict], skipped: list[dict]):
    """The ``training`` block of ``model.json`` (deterministic: no wall-clock figures)."""
    from training.provenance import code_version

    model = result.model
    axes = [AXES[a] for a in model.axes]
    saturation = integral_saturation(model).detach().tolist()
    limits = pid_integral_limits(model, DEFAULT_RATE_GAINS).tolist()
    return {
        "seed": config.seed,
        "config": config.to_json(),
        "code_version": code_version(),
        "torch_version": torch.__version__,
        # The kernels torch dispatched to (AVX2, AVX512, ...): vectorised sums and fused multiply-adds round
        # differently per instruction set, so the same recipe gives other bits on another one.
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "data_sha256": data_files,
        "skipped_data": skipped,
        "train_flights": result.train_names,
        "val_flights": result.val_names,
        "normalisation": {
            "target_scale": {
                a: dict(zip(TERMS, map(float, row), strict=True))
                for a, row in zip(axes, result.target_scale, strict=True)
            },
            "sum_scale": {a: float(v) for a, v in zip(axes, result.sum_scale, strict=True)},
            "meaning": "loss targets are PID term / target_scale (std of the term over the training "
            "flights); the sum term's are (P + I + D) / sum_scale",
        },
        "validation_losses": {
            "best_epoch": result.best_epoch,
            "best": dict(result.best_val),
            "per_epoch": result.history,
        },
        "best_epoch": result.best_epoch,
        "epochs_run": len(result.history) - 1,
        "stopped_because": result.stopped_because,
        "integral_saturation": {
            a: {"network": s, "pid_ki_ilimit": lim}
            for a, s, lim in zip(axes, saturation, limits, strict=True)
        },
    }


def save_model(
    out: str | Path,
    result: TrainResult,
    config: TrainConfig,
    data: TrainingData,
    name: str | None = None,
    overwrite: bool = False,
    created: str | None = None,
):
    """Write the model directory: model.json, weights.snnw (``training.models``) and checkpoint.pt."""
    from training.models import CHECKPOINT_FILE, write_model_dir

    out = Path(out)
    rng_kind = RngKind[config.rng_kind.upper()]
    params = result.model.to_params(rng_kind=rng_kind, rng_seed=config.rng_seed)
    meta = training_metadata(result, config, data.files, data.skipped)
    directory = write_model_dir(
        out, params, name or out.name, training=meta, overwrite=overwrite, created=created
    )
    checkpoint = {
        "state_dict": result.model.state_dict(),
        "axes": list(result.model.axes),
        "groups": result.model.groups,
        "config": config.to_json(),
        "target_scale": result.target_scale,
        "sum_scale": result.sum_scale,
        "history": result.history,
    }
    _write_checkpoint(out / CHECKPOINT_FILE, checkpoint)
    return directory


def _write_checkpoint(path: Path, checkpoint: dict) -> None:
    """checkpoint.pt complete or not at all: serialised in memory, then written atomically. If it cannot be
    written (a full disk), the model beside it is complete and the error says so; a checkpoint left from an
    earlier model is removed, so none is ever taken for this model's."""
    from neurocf_common.atomic import write_bytes_atomic

    buffer = io.BytesIO()
    torch.save(checkpoint, buffer)
    try:
        write_bytes_atomic(path, buffer.getvalue(), "the training checkpoint")
    except UserFacingError as exc:
        path.unlink(missing_ok=True)
        raise UserFacingError(
            f"{exc}. The model itself is complete in {path.parent} (model.json, weights.snnw); only "
            "the checkpoint (needed to continue training) is missing"
        ) from None
