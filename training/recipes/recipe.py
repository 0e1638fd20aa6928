"""A recipe: all that decides a shipped model, in one YAML file, so that the model rebuilds bit for bit.

A recipe is a mapping with ``name`` and ``created`` (written into ``model.json`` as they are: the blob's
``model_id`` hashes ``model.json``, so neither may depend on when or where the recipe ran), ``train``
(a training config: an optional ``preset`` and settings, ``training.config``) and one data source:

- ``synthetic``: ``seed``, ``n_flights``, ``duration_s``, ``kind`` (``training.data.synthetic``; flight i
  uses the seed sequence [seed, i]); the sha256 of each flight's arrays stands in for a file's hash;
- ``flights``: flight paths relative to a data root given when the recipe runs (the real flights of
  ``../shared/data/crazyflie-suite``), loaded as ``groundstation train --data`` loads them, in the
  recipe's order.

With the training loop's fixed thread count and seeded generators (``training.train``) a rerun on the
same code and data writes the same ``model.json``, ``weights.snnw`` and ``checkpoint.pt``.
``expected_provenance`` gives what a model built from the recipe now would record (code version, config,
data hashes) without training, so that a committed model can be checked against its recipe.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

from neurocf_common.errors import UserFacingError
from neurocf_common.files import read_input_text
from training.config import TrainConfig, apply_overrides, preset_config
from training.data.segments import flight_window
from training.data.synthetic import synthetic_flight
from training.models import WEIGHTS_FILE
from training.provenance import code_version
from training.snn.modules import axis_indices
from training.train import TrainingData, build_model, load_training_data, save_model, train
from training.windows import flight_series

DATA_SOURCES = ("synthetic", "flights")


def _flight_sha256(flight) -> str:
    digest = hashlib.sha256()
    for name in ("setpoint", "gyro", "pid_p", "pid_i", "pid_d"):
        digest.update(np.ascontiguousarray(getattr(flight, name)).tobytes())
    return digest.hexdigest()


def read_recipe(path: Path) -> dict:
    text = read_input_text(Path(path), "a training recipe", 1 << 20)
    try:
        recipe = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserFacingError(f"{path}: cannot read the recipe ({exc})") from None
    required = ("name", "created", "train")
    if not isinstance(recipe, Mapping) or any(k not in recipe for k in required):
        raise UserFacingError(
            f"{path}: a recipe is a mapping with {', '.join(required)} and synthetic or flights"
        )
    if sum(k in recipe for k in DATA_SOURCES) != 1:
        raise UserFacingError(f"{path}: a recipe names its data with exactly one of synthetic or flights")
    return dict(recipe)


def recipe_config(recipe: Mapping, where: str) -> TrainConfig:
    settings = dict(recipe["train"])
    preset = settings.pop("preset", None)
    config = preset_config(preset) if preset else TrainConfig()
    return apply_overrides(config, settings, where)


def synthetic_data(spec: Mapping, axes: tuple[int, ...], where: str) -> TrainingData:
    needs = f"{where}: synthetic needs seed and n_flights (integers), duration_s (seconds) and kind"
    if not isinstance(spec, Mapping) or any(
        k not in spec for k in ("seed", "n_flights", "duration_s", "kind")
    ):
        raise UserFacingError(needs)
    seed, n, duration, kind = spec["seed"], spec["n_flights"], spec["duration_s"], spec["kind"]
    # typed as YAML parsed them: a quoted "8" or a boolean is refused, never converted
    if any(isinstance(v, bool) or not isinstance(v, int) for v in (seed, n)) or not isinstance(kind, str):
        raise UserFacingError(needs)
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise UserFacingError(needs)
    duration = float(duration)
    data = TrainingData([])
    for index in range(n):
        flight = synthetic_flight([seed, index], duration, kind)
        data.flights.append(flight_series(flight, axes, flight_window(flight)))
        data.files.append(
            {
                "file": f"synthetic:{kind}:{seed}-{index}:{duration}s",
                "name": flight.name,
                "sha256": _flight_sha256(flight),
            }
        )
    return data


def flight_paths(recipe: Mapping, data_root: Path | None, where: str) -> list[Path]:
    """The recipe's flights under ``data_root``, in the recipe's order."""
    flights = recipe["flights"]
    if not isinstance(flights, list) or not flights or not all(isinstance(f, str) for f in flights):
        raise UserFacingError(f"{where}: flights is a list of paths relative to the data root")
    if data_root is None:
        raise UserFacingError(f"{where}: the recipe trains on recorded flights; give their root, --data-root")
    return [Path(data_root) / f for f in flights]


def recipe_data(recipe: Mapping, axes: tuple[int, ...], where: str, data_root: Path | None) -> TrainingData:
    if "synthetic" in recipe:
        return synthetic_data(recipe["synthetic"], axes, where)
    return load_training_data(flight_paths(recipe, data_root, where), axes)


def expected_provenance(recipe_path: Path, data_root: Path | None = None) -> dict:
    """What a model built from the recipe now records, without training: ``name``, ``created``,
    ``code_version``, ``config`` and, for synthetic flights or with ``data_root``, ``data_sha256``."""
    recipe = read_recipe(recipe_path)
    config = recipe_config(recipe, str(recipe_path))
    expected = {
        "name": str(recipe["name"]),
        "created": str(recipe["created"]),
        "code_version": code_version(),
        "config": config.to_json(),
    }
    if "synthetic" in recipe or data_root is not None:
        axes = axis_indices(config.axes if isinstance(config.axes, str) else list(config.axes))
        expected["data_sha256"] = recipe_data(recipe, axes, str(recipe_path), data_root).files
    return expected


def build(recipe_path: Path, out: Path, progress=None, data_root: Path | None = None) -> Path:
    """Train and write the model directory; returns the path of its blob."""
    recipe = read_recipe(recipe_path)
    config = recipe_config(recipe, str(recipe_path))
    model = build_model(config)
    data = recipe_data(recipe, model.axes, str(recipe_path), data_root)
    result = train(data, config, progress or (lambda event: None), initial=model)
    if result.cancelled:
        raise UserFacingError(f"interrupted: {out} was not written (a recipe's model must be complete)")
    save_model(
        out, result, config, data, name=str(recipe["name"]), overwrite=True, created=str(recipe["created"])
    )
    return out / WEIGHTS_FILE
