"""Fixtures of the NIR tests: a default-shaped model, the authors' network, and graph files of both."""

from __future__ import annotations

import pytest

from training.nir import export_nir


def default_shaped_params():
    """Deterministic parameters of the project's default shape (3 axes, 40 groups per term, IWTA on I),
    from the PID-matched initialisation training starts from (its D membranes do not leak: decay 1)."""
    from training.pid import DEFAULT_RATE_GAINS
    from training.snn.modules import SpikingRateController, init_from_pid
    from training.snn.params import InputKind

    model = SpikingRateController((0, 1, 2), {"p": 40, "i": 40, "d": 40}, (InputKind.ERROR,) * 3, 0b010)
    init_from_pid(model, DEFAULT_RATE_GAINS, seed=0)
    return model.to_params(rng_seed=7)


@pytest.fixture(scope="session")
def default_params():
    return default_shaped_params()


@pytest.fixture(scope="session")
def tinysnn_params(shared_data):
    from training.tinysnn import import_tinysnn

    return import_tinysnn(shared_data / "tinysnn" / "model_v2.pt")


@pytest.fixture(scope="session")
def default_file(default_params, tmp_path_factory):
    path = tmp_path_factory.mktemp("nir") / "default.nir"
    export_nir(default_params, path)
    return path


@pytest.fixture(scope="session")
def tinysnn_file(tinysnn_params, tmp_path_factory):
    path = tmp_path_factory.mktemp("nir") / "tinysnn.nir"
    export_nir(tinysnn_params, path)
    return path
