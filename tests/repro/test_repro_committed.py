"""The committed models are what their recipes build on the current code: the code version, the config,
the data hashes, the name and the creation stamp they record are the ones a build would record now, and
the checkpoint holds the blob's parameters. A change to training code without retraining fails here
(retrain with `make default-model` / `make train-real` and commit the model)."""

from __future__ import annotations

import torch

from neurocf_common.paths import MODELS
from training.models import load_model_dir
from training.recipes import default_model, real_model
from training.recipes.recipe import expected_provenance
from training.snn.blob import write_blob
from training.snn.modules import SpikingRateController
from training.snn.params import RngKind

RETRAIN = {"default": "make default-model", "real": "make train-real"}


def _check_recorded(name: str, expected: dict) -> dict:
    meta = load_model_dir(MODELS / name).meta  # also checks that the blob belongs to this model.json
    training = meta["training"]
    hint = f"models/{name} is stale: {RETRAIN[name]}, then commit models/{name}"
    assert training["code_version"] == expected["code_version"], hint
    assert training["config"] == expected["config"], hint
    assert (meta["name"], meta["created"]) == (expected["name"], expected["created"]), hint
    if "data_sha256" in expected:
        assert training["data_sha256"] == expected["data_sha256"], hint
    # torch is pinned (pyproject.toml); another release may round differently.
    assert training["torch_version"].split("+")[0] == torch.__version__.split("+")[0], hint
    return meta


def _checkpoint_holds_the_blob(name: str) -> None:
    model_dir = load_model_dir(MODELS / name)
    checkpoint = torch.load(MODELS / name / "checkpoint.pt", map_location="cpu", weights_only=False)
    model = SpikingRateController.from_params(model_dir.params)
    model.load_state_dict(checkpoint["state_dict"])
    params = model.to_params(
        RngKind(model_dir.params.rng_kind), model_dir.params.rng_seed, model_dir.params.model_id
    )
    assert write_blob(params) == (MODELS / name / "weights.snnw").read_bytes()


def test_models_default_is_what_its_recipe_builds_now():
    _check_recorded("default", expected_provenance(default_model.RECIPE))
    _checkpoint_holds_the_blob("default")


def test_models_real_records_its_recipe_and_the_current_code():
    _check_recorded("real", expected_provenance(real_model.RECIPE))
    _checkpoint_holds_the_blob("real")


def test_models_real_was_trained_on_the_recipes_flights_as_they_are(shared_data):
    _check_recorded("real", expected_provenance(real_model.RECIPE, shared_data / "crazyflie-suite"))
