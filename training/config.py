"""Training configuration: one frozen dataclass, from a preset, a YAML file and command-line overrides.

Precedence (later wins): the defaults below < ``--preset NAME`` < ``--config FILE`` < explicit options
(``--epochs``, ``--axis``). Unknown keys or values of the wrong type are refused with the file's name.
The whole resolved config is stored in the model's ``model.json``, so a model says how it was made.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from neurocf_common.errors import UserFacingError
from neurocf_common.files import read_input_text

LR_SCHEDULES = ("constant", "cosine", "step")
INPUT_KINDS = ("error", "measurement")
DEVICES = ("auto", "cpu", "cuda")
BATCHINGS = ("streams", "windows")


@dataclass(frozen=True)
class TrainConfig:
    seed: int = 1
    axes: str | tuple[str, ...] = "all"  # "all", one axis name, or a list of names
    groups: Mapping[str, int] = field(default_factory=lambda: {"p": 40, "i": 40, "d": 40})
    input_kind: Mapping[str, str] = field(default_factory=lambda: {"p": "error", "i": "error", "d": "error"})
    surrogate_alpha: float = 2.0
    detach_reset: bool = True
    train_thresholds: bool = False
    init_jitter: float = 0.02
    quiet_encoders: tuple[str, ...] = ("p", "d")  # pathways initialised with α = 0 (modules.init_from_pid)
    epochs: int = 20
    batches_per_epoch: int = 16
    batch_size: int = 8
    batching: str = "streams"  # "streams": whole flights, state carried; "windows": random windows + warm-up
    window_steps: int = 200  # steps with loss (BPTT length)
    warmup_steps: int = 200  # "windows" only: steps before each window from a zero state, no loss or gradient
    window_stride: int = 20  # candidate window starts lie on this grid
    lr: float = 0.001
    lr_schedule: str = "cosine"
    lr_min_fraction: float = 0.1
    grad_clip: float = 1.0
    patience: int = 6  # epochs without a better validation loss before stopping
    val_fraction: float = 0.25  # of the flights (split by flight, never by sample)
    val_flights: tuple[str, ...] = ()  # names or file names; overrides val_fraction when given
    val_max_steps: int = 0  # 0: score each validation flight's whole window
    loss_mse: float = 1.0
    loss_corr: float = 1.0
    loss_penalty: float = 1.0
    loss_saturation: float = 1.0
    # Weight of the loss term on P + I + D against the target's sum (training.loss); 0: off.
    loss_sum: float = 0.0
    saturation_tolerance: float = 0.05
    threads: int = 2
    device: str = "cpu"
    rng_kind: str = "ctrhash32"
    rng_seed: int = 1
    # Pathways whose readout leak τ is fixed at the given value instead of trained: a trained τ drifts up
    # (smoother, better open-loop ρ on noisy targets) into a lag that destabilises the closed rate loop.
    readout_tau: Mapping[str, float] = field(default_factory=dict)
    # > 0: the D target is the PID's D low-passed (zero phase, metrics.band_limit) at this cutoff, the band
    # a rate controller acts in; the raw D is mostly vibration above it. 0: the raw D.
    d_target_cutoff_hz: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if self.lr_schedule not in LR_SCHEDULES:
            problems.append(f"lr_schedule {self.lr_schedule!r} is not one of {', '.join(LR_SCHEDULES)}")
        if self.device not in DEVICES:
            problems.append(f"device {self.device!r} is not one of {', '.join(DEVICES)}")
        if self.rng_kind not in ("ctrhash32", "ctrhash32s", "mt19937"):
            problems.append(f"rng_kind {self.rng_kind!r} is not ctrhash32, ctrhash32s or mt19937")
        if set(self.groups) != {"p", "i", "d"} or any(int(v) < 1 for v in self.groups.values()):
            problems.append(f"groups must give p, i and d, each >= 1; got {dict(self.groups)}")
        if set(self.input_kind) != {"p", "i", "d"} or any(
            v not in INPUT_KINDS for v in self.input_kind.values()
        ):
            problems.append(
                f"input_kind must map p, i and d to error or measurement; got {dict(self.input_kind)}"
            )
        for name in ("epochs", "batches_per_epoch", "batch_size", "window_steps", "window_stride", "threads"):
            if int(getattr(self, name)) < 1:
                problems.append(f"{name} must be >= 1")
        if self.warmup_steps < 0 or self.val_max_steps < 0:
            problems.append("warmup_steps and val_max_steps must be >= 0")
        if not 0.0 < self.val_fraction < 1.0:
            problems.append("val_fraction must be between 0 and 1")
        if self.lr <= 0 or self.grad_clip <= 0 or self.surrogate_alpha <= 0:
            problems.append("lr, grad_clip and surrogate_alpha must be positive")
        if not set(self.quiet_encoders) <= {"p", "d"}:
            problems.append(f"quiet_encoders may name p and d only, got {list(self.quiet_encoders)}")
        if not set(self.readout_tau) <= {"p", "i", "d"} or any(
            not 0.0 <= float(v) < 1.0 for v in self.readout_tau.values()
        ):
            problems.append(f"readout_tau maps p, i or d to a τ in [0, 1); got {dict(self.readout_tau)}")
        if self.loss_sum < 0:
            problems.append("loss_sum must be >= 0 (0: no sum term)")
        if not 0.0 <= self.d_target_cutoff_hz < 250.0:
            problems.append("d_target_cutoff_hz must be in [0, 250) (0: the raw D target)")
        if self.batching not in BATCHINGS:
            problems.append(f"batching {self.batching!r} is not one of {', '.join(BATCHINGS)}")
        if problems:
            raise ValueError("; ".join(problems))

    def to_json(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["groups"] = dict(self.groups)
        data["input_kind"] = dict(self.input_kind)
        data["axes"] = self.axes if isinstance(self.axes, str) else list(self.axes)
        data["val_flights"] = list(self.val_flights)
        data["quiet_encoders"] = list(self.quiet_encoders)
        data["readout_tau"] = dict(self.readout_tau)
        return data


PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    # A few seconds: for tests and for checking a setup end to end.
    "tiny": {
        "groups": {"p": 4, "i": 4, "d": 4},
        "epochs": 2,
        "batches_per_epoch": 3,
        "batch_size": 4,
        "window_steps": 40,
        "warmup_steps": 20,
        "val_max_steps": 400,
    },
    # The shipped default model: a few minutes on a 2-core CPU.
    "quick": {"epochs": 10, "batches_per_epoch": 12, "val_max_steps": 3000},
    # Longer windows and runs, closer to the paper's training.
    "paper": {
        "epochs": 60,
        "batches_per_epoch": 32,
        "window_steps": 500,
        "warmup_steps": 500,
        "patience": 10,
    },
}

_FIELDS = {f.name: f for f in dataclasses.fields(TrainConfig)}
RECIPES_DIR = Path(__file__).resolve().parent / "recipes"


def _file_preset(name: str) -> dict[str, Any]:
    """A preset shipped as a flat YAML training config in ``training/recipes/`` (``real.yaml``)."""
    path = RECIPES_DIR / f"{name}.yaml"
    content = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(content, Mapping):
        raise UserFacingError(f"{path}: a preset is a mapping of settings")
    return dict(content)


# Real flights (`make train-real`): the held-out flights are listed in the file.
PRESETS["real"] = _file_preset("real")


def _coerce(name: str, value: Any, where: str) -> Any:
    default = TrainConfig()
    current = getattr(default, name)
    if name == "axes":
        if isinstance(value, str):
            return value
        if isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
            return tuple(value)
    elif name in ("groups", "input_kind"):
        if isinstance(value, Mapping):
            merged = dict(current)
            merged.update(value)
            return merged
    elif name == "readout_tau":
        if isinstance(value, Mapping) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value.values()
        ):
            return {str(k): float(v) for k, v in value.items()}
    elif name in ("val_flights", "quiet_encoders"):
        if isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
            return tuple(value)
    elif isinstance(current, bool):
        if isinstance(value, bool):
            return value
    elif isinstance(current, int):
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif isinstance(current, float):
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    elif isinstance(current, str):
        if isinstance(value, str):
            return value
    raise UserFacingError(f"{where}: {name} = {value!r} has the wrong type (expected like {current!r})")


def apply_overrides(config: TrainConfig, overrides: Mapping[str, Any], where: str) -> TrainConfig:
    """A copy of ``config`` with ``overrides`` applied; ``where`` names their source in errors."""
    unknown = sorted(set(overrides) - set(_FIELDS))
    if unknown:
        raise UserFacingError(
            f"{where}: unknown setting(s) {', '.join(unknown)}; known: {', '.join(_FIELDS)}"
        )
    values = {name: _coerce(name, value, where) for name, value in overrides.items()}
    try:
        return dataclasses.replace(config, **values)
    except ValueError as exc:
        raise UserFacingError(f"{where}: {exc}") from None


def load_config_file(path: str | Path, base: TrainConfig | None = None) -> TrainConfig:
    path = Path(path)
    text = read_input_text(path, "a training config", 1 << 20)
    try:
        content = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserFacingError(f"{path}: not valid YAML ({exc})") from None
    if content is None:
        content = {}
    if not isinstance(content, Mapping):
        raise UserFacingError(
            f"{path}: a training config must be a mapping of settings, got {type(content).__name__}"
        )
    preset = content.pop("preset", None)
    config = base or TrainConfig()
    if preset is not None:
        config = preset_config(str(preset), config)
    return apply_overrides(config, content, str(path))


def preset_config(name: str, base: TrainConfig | None = None) -> TrainConfig:
    if name not in PRESETS:
        raise UserFacingError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return apply_overrides(base or TrainConfig(), PRESETS[name], f"preset {name}")


def resolve_config(
    preset: str | None = None,
    config_file: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> TrainConfig:
    """defaults < preset < config file < overrides."""
    config = TrainConfig()
    if preset:
        config = preset_config(preset, config)
    if config_file:
        config = load_config_file(config_file, config)
    if overrides:
        config = apply_overrides(config, overrides, "command line")
    return config
