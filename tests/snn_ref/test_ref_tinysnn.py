"""The import of the authors' state dict: the restricted reader and the §7 rounding rule."""

from __future__ import annotations

import pickle
import zipfile

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.tinysnn import read_state_dict, round_decimals


def test_the_restricted_reader_matches_torch(shared_data):
    import torch

    path = shared_data / "tinysnn" / "model_v2.pt"
    expected = torch.load(path, weights_only=True)
    mine = read_state_dict(path)
    assert set(mine) == set(expected) and len(mine) == 40
    for key, tensor in expected.items():
        assert np.array_equal(mine[key], tensor.numpy()), key


def test_the_reader_refuses_foreign_globals(tmp_path):
    class Exploit:
        def __reduce__(self):
            return (print, ("this must never run",))

    path = tmp_path / "evil.pt"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("archive/data.pkl", pickle.dumps({"w": Exploit()}, protocol=2))
    with pytest.raises(UserFacingError, match=r"refusing (__builtin__|builtins)\.print"):
        read_state_dict(path)


def test_missing_keys_are_named(tmp_path):
    from training.tinysnn import params_from_state_dict

    with pytest.raises(UserFacingError, match="missing p_gain"):
        params_from_state_dict({"alpha": np.zeros(1, np.float32)}, tmp_path / "x.pt")


def test_rounding_is_the_headers_decimal_round_trip():
    values = np.array([0.12345649, -0.12345651, 0.9778743, 1.8481702], dtype=np.float32)
    assert round_decimals(values, 6).tolist() == [
        np.float32(0.123456),
        np.float32(-0.123457),
        np.float32(0.977874),
        np.float32(1.84817),
    ]
    assert round_decimals(np.array([1.8481702], np.float32), 5)[0] == np.float32(1.84817)
