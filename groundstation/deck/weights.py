"""Which weight blob a ``--model`` argument names, as the bytes the deck loads.

Any ``--model`` spec that yields a spiking network (training/models.py) is accepted: a model directory
or a ``.snnw`` file is sent byte for byte (its own CRC and model id kept); a network that exists only as
parameters (``tinysnn:PATH``) is serialised with ``write_blob``. PID specs are refused: the deck runs
only the SNN. Without a spec the project's default model (``models/default/``) is meant."""

from __future__ import annotations

from dataclasses import dataclass

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DEFAULT_MODEL
from training.models import WEIGHTS_FILE, resolve_model
from training.snn.blob import write_blob
from training.snn.params import NetworkParams


@dataclass(frozen=True)
class DeckWeights:
    name: str
    blob: bytes
    params: NetworkParams


def deck_weights(spec: str | None) -> DeckWeights:
    spec = str(spec) if spec else str(DEFAULT_MODEL)
    model = resolve_model(spec)
    if model.kind != "snn" or model.params is None:
        raise UserFacingError(f"{spec!r} is a PID, not a spiking network: the deck runs only SNN weights")
    if model.spec.startswith("tinysnn:") or model.path is None:
        return DeckWeights(model.name, write_blob(model.params), model.params)
    blob_path = model.path / WEIGHTS_FILE if model.path.is_dir() else model.path
    try:
        blob = blob_path.read_bytes()
    except OSError as exc:
        raise UserFacingError(f"cannot read {blob_path}: {exc.strerror}") from exc
    return DeckWeights(model.name, blob, model.params)
