"""Model directories and the one ``--model`` grammar (``docs/model-directory.md``).

A model directory holds ``model.json`` (what the model is and how it was made), ``weights.snnw`` (the
deployed parameters as a weight blob) and optionally ``checkpoint.pt`` (the torch training state). The
blob's ``model_id`` is the first 16 bytes of the sha256 of ``model.json``, so a blob knows which
description it belongs to; ``model.json`` does not hash the weights (that would be circular).

``resolve_model(spec)`` accepts, everywhere a model is asked for:

- a model directory,
- a weight blob file (``*.snnw``, or any file starting with the blob magic),
- ``pid`` or ``pid:kp=..,ki=..,kd=..[,ilimit=..]``: the Crazyflie's reference rate PID (the gains replace
  roll's and pitch's; yaw keeps the firmware's),
- ``tinysnn:PATH``: the authors' state dict, imported on the fly.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from neurocf_common.atomic import write_bytes_atomic as atomic_write
from neurocf_common.errors import UserFacingError
from neurocf_common.files import MIB, read_input_bytes
from training.pid import DEFAULT_RATE_GAINS, PidGains, rate_pid_terms
from training.snn.blob import MAGIC, read_blob, write_blob
from training.snn.params import AXES, TERMS, InputKind, NetworkParams, RngKind

MODEL_FORMAT = "neuro-crazyflie-model"
MODEL_FORMAT_VERSION = 1
MODEL_JSON = "model.json"
WEIGHTS_FILE = "weights.snnw"
CHECKPOINT_FILE = "checkpoint.pt"
_PID_GAIN_KEYS = {"kp": "kp", "ki": "ki", "kd": "kd", "ilimit": "i_limit"}


# --------------------------------------------------------------------------------------------- metadata


def settings_summary(params: NetworkParams) -> dict:
    """The human-readable settings block of ``model.json``, derived from the parameters."""
    first = params.param_sets[0]
    return {
        "rng": RngKind(params.rng_kind).name.lower(),
        "rng_seed": params.rng_seed,
        "axes": [AXES[a] for a in params.active_axes()],
        "n_units": dict(zip(TERMS, params.n_units, strict=True)),
        "n_param_sets": len(params.param_sets),
        "axis_param_set": {AXES[a]: params.axis_param_set[a] for a in params.active_axes()},
        "iwta": [t for k, t in enumerate(TERMS) if params.iwta_mask >> k & 1],
        "input_kind": {t: InputKind(k).name.lower() for t, k in zip(TERMS, params.input_kind, strict=True)},
        "input_scale": {t: first.pathway(t).input_scale for t in TERMS},
        "out_scale": {t: float(first.pathway(t).out_scale) for t in TERMS},
        "param_decimals": params.param_decimals,
    }


def sha256_file(path: str | Path) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as file:
        for chunk in iter(lambda: file.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


@dataclass(frozen=True)
class ModelDirectory:
    path: Path
    meta: dict
    params: NetworkParams

    @property
    def name(self) -> str:
        return str(self.meta.get("name") or self.path.name)

    @property
    def checkpoint(self) -> Path | None:
        candidate = self.path / CHECKPOINT_FILE
        return candidate if candidate.is_file() else None


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` complete or not at all (``neurocf_common.atomic``); a full or read-only
    disk is one UserFacingError and leaves the old file, if any, as it was."""
    atomic_write(path, data)


# The largest file read as a model part: a blob holds at most three parameter sets of three pathways of
# up to a few thousand units (a few MiB); model.json is a page of settings and training figures.
MAX_BLOB_BYTES = 16 * MIB
MAX_MODEL_JSON_BYTES = 16 * MIB


def write_model_dir(
    path: str | Path,
    params: NetworkParams,
    name: str,
    *,
    training: Mapping | None = None,
    source: Mapping | None = None,
    overwrite: bool = False,
    created: str | None = None,
) -> ModelDirectory:
    """Write ``model.json`` and ``weights.snnw`` (the blob stamped with model.json's id).

    ``training``: seed, config, code_version, data_sha256, normalisation, validation_losses (snn-train);
    ``source``: where the parameters came from when not trained here (e.g. the tinysnn import).
    An existing model directory is replaced only with ``overwrite``; other files in it are kept.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserFacingError(f"{path}: exists and is not a directory; choose another --out")
    had_model = (path / MODEL_JSON).exists()
    if had_model and not overwrite:
        raise UserFacingError(f"{path}: already holds a model; remove it or pass --force to replace it")
    meta = {
        "format": MODEL_FORMAT,
        "format_version": MODEL_FORMAT_VERSION,
        "name": name,
        "created": created or dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "kind": "snn",
        "settings": settings_summary(params),
        "source": dict(source) if source else None,
        "training": dict(training) if training else None,
    }
    try:
        meta_bytes = (json.dumps(meta, indent=2, allow_nan=False) + "\n").encode()
    except (TypeError, ValueError) as exc:
        raise UserFacingError(f"{path}: the model metadata is not plain JSON ({exc})") from None
    stamped = replace(params, model_id=hashlib.sha256(meta_bytes).digest()[:16])
    blob = write_blob(stamped)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserFacingError(f"{path}: cannot create the model directory: {exc.strerror}") from None
    # Each file is replaced atomically; if the second fails the pair no longer matches (model_id), so
    # the directory never reads as a valid model made of an old and a new half.
    atomic_write(path / MODEL_JSON, meta_bytes, "model.json")
    try:
        atomic_write(path / WEIGHTS_FILE, blob, "the weight blob")
    except UserFacingError:
        if not had_model:
            (path / MODEL_JSON).unlink(missing_ok=True)
        raise
    return ModelDirectory(path, meta, stamped)


def load_model_dir(path: str | Path) -> ModelDirectory:
    """Read and check a model directory: format, blob validity, and that the blob belongs to model.json."""
    path = Path(path)
    meta_path, weights_path = path / MODEL_JSON, path / WEIGHTS_FILE
    if not meta_path.exists() and not meta_path.is_symlink():
        raise UserFacingError(f"{path}: not a model directory (no {MODEL_JSON})")
    meta_bytes = read_input_bytes(meta_path, "a model description", MAX_MODEL_JSON_BYTES)
    try:
        meta = json.loads(meta_bytes)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UserFacingError(f"{meta_path}: not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise UserFacingError(f"{meta_path}: not a model description (format is not {MODEL_FORMAT!r})")
    if meta.get("format_version") != MODEL_FORMAT_VERSION:
        raise UserFacingError(
            f"{meta_path}: model format version {meta.get('format_version')!r}; this version reads "
            f"{MODEL_FORMAT_VERSION}"
        )
    if not weights_path.exists() and not weights_path.is_symlink():
        raise UserFacingError(f"{path}: the model has no {WEIGHTS_FILE}")
    params = read_blob(read_input_bytes(weights_path, "a weight blob", MAX_BLOB_BYTES), str(weights_path))
    expected_id = hashlib.sha256(meta_bytes).digest()[:16]
    if params.model_id != expected_id:
        raise UserFacingError(
            f"{weights_path}: belongs to another model.json (model_id {params.model_id.hex()}, this "
            f"model.json hashes to {expected_id.hex()}); was one of the files replaced by hand?"
        )
    return ModelDirectory(path, meta, params)


# --------------------------------------------------------------------------------------------- resolving


@dataclass(frozen=True)
class ResolvedModel:
    """Anything ``--model`` can name, ready to run open loop."""

    kind: str  # "snn" or "pid"
    name: str
    spec: str
    params: NetworkParams | None = None
    pid_gains: Mapping[str, PidGains] | None = None
    meta: dict | None = field(default=None, repr=False)
    path: Path | None = None

    def run_open_loop(self, setpoint, measured, armed=None) -> np.ndarray:
        """Terms [T, 3 axes, 3 terms (p, i, d)] f32 for setpoint and measured rates [T, 3] (deg/s; pitch
        measured as −gyro.y), armed [T] (false: reset at that step; default all armed)."""
        setpoint = np.asarray(setpoint, dtype=np.float32)
        measured = np.asarray(measured, dtype=np.float32)
        if self.kind == "snn":
            from training.snn.reference import ReferenceNetwork

            return ReferenceNetwork(self.params).run(setpoint, measured, armed).terms
        gyro = np.stack([measured[:, 0], -measured[:, 1], measured[:, 2]], axis=1)
        reset = None if armed is None else ~np.asarray(armed, dtype=bool)
        out = rate_pid_terms(setpoint, gyro, self.pid_gains, reset_mask=reset)
        return np.stack([out["p"], out["i"], out["d"]], axis=2).astype(np.float32)


def parse_pid_spec(spec: str) -> dict[str, PidGains]:
    """``pid`` or ``pid:kp=250,ki=500,kd=2.5[,ilimit=33.3]`` -> per-axis gains."""
    gains = dict(DEFAULT_RATE_GAINS)
    _, _, rest = spec.partition(":")
    if not rest:
        return gains
    overrides = {}
    for item in rest.split(","):
        key, sep, value = item.partition("=")
        key = key.strip().lower()
        if not sep or key not in _PID_GAIN_KEYS:
            raise UserFacingError(
                f"{spec!r}: bad PID gain {item!r}; expected kp=, ki=, kd= or ilimit= with a number"
            )
        try:
            number = float(value)
        except ValueError:
            raise UserFacingError(f"{spec!r}: {key} must be a number, got {value!r}") from None
        if not np.isfinite(number):
            raise UserFacingError(f"{spec!r}: {key} must be finite, got {value!r}")
        overrides[_PID_GAIN_KEYS[key]] = number
    for axis in ("roll", "pitch"):
        gains[axis] = replace(gains[axis], **overrides)
    return gains


def _not_a_model(spec: str, why: str = "") -> UserFacingError:
    return UserFacingError(
        f"{spec!r} is not a model{': ' + why if why else ''}: expected a model directory, a .snnw blob, "
        "'pid[:gains]' or 'tinysnn:PATH'"
    )


def resolve_model(spec: str) -> ResolvedModel:
    """One ``--model`` argument -> ``ResolvedModel`` (grammar in the module docstring)."""
    spec = str(spec)
    if spec == "pid" or spec.startswith("pid:"):
        return ResolvedModel("pid", spec, spec, pid_gains=parse_pid_spec(spec))
    if spec.startswith("tinysnn:"):
        from training.tinysnn import import_tinysnn

        path = Path(spec[len("tinysnn:") :])
        return ResolvedModel("snn", f"tinysnn:{path.name}", spec, params=import_tinysnn(path), path=path)
    path = Path(spec)
    if path.is_dir():
        if not (path / MODEL_JSON).exists():
            raise _not_a_model(spec, f"the directory has no {MODEL_JSON}")
        model = load_model_dir(path)
        return ResolvedModel("snn", model.name, spec, params=model.params, meta=model.meta, path=path)
    if spec and (path.exists() or path.is_symlink()):
        data = read_input_bytes(path, "a weight blob", MAX_BLOB_BYTES)  # a FIFO or a device is refused
        if path.suffix == ".snnw" or data[:4] == MAGIC:
            return ResolvedModel("snn", path.stem, spec, params=read_blob(data, str(path)), path=path)
        raise _not_a_model(spec, "the file is not a weight blob")
    raise _not_a_model(spec, "no such file or directory" if spec else "empty")
