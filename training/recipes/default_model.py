"""Build the shipped default model, ``models/default/``, from ``default.yaml``, reproducibly.

    python -m training.recipes.default_model [--recipe FILE] [--out DIR]

The flights are synthetic (``training.data.synthetic``, seeds from the recipe), so no data file is needed
and nothing outside the repository is read. The recipe fixes ``created``, every seed and the config; with
deterministic torch algorithms and a fixed thread count a rerun on the same code writes the same
``model.json`` and ``weights.snnw`` (same sha256). The sha256 of each synthetic flight's arrays stands in
for the data files' hashes.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

from neurocf_common.errors import UserFacingError
from neurocf_common.files import read_input_text
from neurocf_common.paths import DEFAULT_MODEL
from training.config import TrainConfig, apply_overrides, preset_config
from training.data.segments import flight_window
from training.data.synthetic import synthetic_flight
from training.models import WEIGHTS_FILE, sha256_file
from training.train import TrainingData, build_model, save_model, train
from training.windows import flight_series

RECIPE = Path(__file__).with_name("default.yaml")
DEFAULT_OUT = DEFAULT_MODEL


def _flight_sha256(flight) -> str:
    digest = hashlib.sha256()
    for name in ("setpoint", "gyro", "pid_p", "pid_i", "pid_d"):
        digest.update(np.ascontiguousarray(getattr(flight, name)).tobytes())
    return digest.hexdigest()


def read_recipe(path: Path) -> dict:
    text = read_input_text(path, "a training recipe", 1 << 20)
    try:
        recipe = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserFacingError(f"{path}: cannot read the recipe ({exc})") from None
    required = ("name", "created", "synthetic", "train")
    if not isinstance(recipe, Mapping) or any(k not in recipe for k in required):
        raise UserFacingError(f"{path}: a recipe is a mapping with {', '.join(required)}")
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


def build(recipe_path: Path = RECIPE, out: Path = DEFAULT_OUT, progress=None) -> Path:
    """Train and write the model directory; returns the path of its blob."""
    recipe = read_recipe(recipe_path)
    config = recipe_config(recipe, str(recipe_path))
    model = build_model(config)
    data = synthetic_data(recipe["synthetic"], model.axes, str(recipe_path))
    result = train(data, config, progress or (lambda event: None), initial=model)
    if result.cancelled:
        raise UserFacingError("interrupted: the default model was not written (it must be complete)")
    save_model(
        out, result, config, data, name=str(recipe["name"]), overwrite=True, created=str(recipe["created"])
    )
    return out / WEIGHTS_FILE


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.recipes.default_model", description=__doc__)
    parser.add_argument("--recipe", type=Path, default=RECIPE)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)

    def report(event) -> None:
        if event.kind != "progress" or "val_loss" in event.data:
            print(f"{event.kind}: {event.message}", file=sys.stderr, flush=True)

    try:
        blob = build(args.recipe, args.out, report)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{blob}: {blob.stat().st_size} bytes, sha256 {sha256_file(blob)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
