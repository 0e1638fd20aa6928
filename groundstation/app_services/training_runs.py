"""Training from the UI: one call that trains and saves like ``groundstation train``, cancellable from
another thread, then evaluates the saved model open loop (on the flights it was given) and exports it.

Cancelling: ``cancel`` (a CancelToken, set from another thread) is polled by ``training.train.train``
after every step; it stops cleanly there and the best model so far is saved.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressCallback
from training.config import resolve_config
from training.evaluation import evaluate, format_table
from training.models import MODEL_JSON, resolve_model, write_bytes_atomic
from training.snn.blob import write_blob
from training.snn.c_header import c_header

EXPORT_FORMATS = ("blob", "c-header")


@dataclass
class TrainingOutcome:
    model_dir: Path
    cancelled: bool
    summary: str
    evaluation: str


def train_and_save(
    data_paths: list[str],
    out: Path,
    preset: str | None,
    config_file: str | None,
    epochs: int | None,
    progress: ProgressCallback,
    cancel: CancelToken,
    overwrite: bool = False,
) -> TrainingOutcome:
    from training.train import build_model, load_training_data, save_model, train

    if not data_paths:
        raise UserFacingError("training needs at least one dataset")
    if (out / MODEL_JSON).exists() and not overwrite:
        raise UserFacingError(f"{out}: already holds a model; choose another directory or allow overwriting")
    overrides = {"epochs": epochs} if epochs is not None else {}
    config = resolve_config(preset, config_file, overrides)
    model = build_model(config)
    data = load_training_data(data_paths, model.axes)

    result = train(data, config, progress, initial=model, cancel=cancel)
    save_model(out, result, config, data, overwrite=overwrite)
    val = result.best_val
    how = "cancelled, best so far" if result.cancelled else result.stopped_because
    summary = (
        f"model written to {out} ({how}); best epoch {result.best_epoch}; validation J {val['loss']:.4f} "
        f"(MSE {val['mse']:.4f}, 1-rho {val['one_minus_rho']:.4f}) in {result.wall_s:.1f} s"
    )
    skipped = [f"skipped {item['file']}: {item['reason']}" for item in data.skipped]
    table = format_table(evaluate(resolve_model(str(out)), flight_paths(data_paths)))
    return TrainingOutcome(out, result.cancelled, "\n".join([summary, *skipped]), table)


def flight_paths(paths: list[str]) -> list[Path]:
    """The flights under ``paths`` as training reads them: a directory without a ``manifest.json`` stands
    for its entries (``training.evaluation.evaluate`` wants the flights themselves)."""
    found: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir() and not (path / "manifest.json").is_file():
            found.extend(sorted(p for p in path.iterdir() if not p.name.startswith(".")))
        else:
            found.append(path)
    return found


def export_model(spec: str, out: Path, fmt: str = "blob", name: str = "snn_default_blob") -> str:
    """Write a model's weights as a blob or a C header (as ``groundstation export``); returns a summary."""
    if fmt not in EXPORT_FORMATS:
        raise UserFacingError(f"export format {fmt!r}: expected one of {', '.join(EXPORT_FORMATS)}")
    model = resolve_model(spec)
    if model.params is None:
        raise UserFacingError(f"{spec}: the PID has no weights to export")
    blob = write_blob(model.params)
    if fmt == "blob":
        write_bytes_atomic(out, blob)
    else:
        try:
            text = c_header(blob, name, source=model.name)
        except ValueError as exc:
            raise UserFacingError(f"C array name: {exc}") from None
        write_bytes_atomic(out, text.encode("utf-8"))
    return f"wrote {out} ({fmt}, {len(blob)}-byte blob, sha256 {hashlib.sha256(blob).hexdigest()[:16]}...)"
