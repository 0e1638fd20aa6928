"""The proof that the reference is exact: the authors' golden traces reproduced byte for byte."""

from __future__ import annotations

import hashlib
import time

import numpy as np
import pytest

from groundstation.cli import main
from training.models import resolve_model
from training.replay import load_replay_inputs, replay_terms

GOLDEN_SHA256 = {
    "golden_snn_flown_log07.csv": "7066801b1dca0a76e34874b17ce39ef5da3c876af34547e247be35938be4d815",
    "golden_pid_flown_log03.csv": "9983c643fd5e9a85f5126443c2b7120d03dc15fd6c693433e05dc60fcded2784",
    "golden_snn_flown_log07_roll_internal_first200.csv": (
        "144e5bc74add5271aeefa8984726a2147b52d7fbe06f1cf04bd8b0f44e7710c1"
    ),
}


@pytest.fixture(scope="module")
def model_dir(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("models") / "tinysnn"
    assert main(["import-tinysnn", str(shared_data / "tinysnn" / "model_v2.pt"), "--out", str(out)]) == 0
    return out


def assert_same_bytes(produced, golden) -> None:
    data, expected = produced.read_bytes(), golden.read_bytes()
    assert hashlib.sha256(expected).hexdigest() == GOLDEN_SHA256[golden.name], "the golden file changed"
    if data != expected:
        for number, (mine, theirs) in enumerate(zip(data.splitlines(), expected.splitlines(), strict=False)):
            assert mine == theirs, f"{golden.name} line {number + 1} differs"
        assert len(data) == len(expected), f"{golden.name}: lengths differ"


def test_snn_flown_log07_and_its_internal_trace(shared_data, model_dir, tmp_path):
    out, internal = tmp_path / "log07.csv", tmp_path / "internal.csv"
    log = shared_data / "crazyflie-suite" / "snn_flown" / "log07"
    args = [
        "replay",
        "--model",
        str(model_dir),
        "--log",
        str(log),
        "--out",
        str(out),
        "--internal",
        str(internal),
    ]
    assert main(args) == 0
    assert_same_bytes(out, shared_data / "tinysnn" / "golden_snn_flown_log07.csv")
    assert_same_bytes(internal, shared_data / "tinysnn" / "golden_snn_flown_log07_roll_internal_first200.csv")


def test_pid_flown_log03_through_the_state_dict_directly(shared_data, tmp_path):
    out = tmp_path / "log03.csv"
    log = shared_data / "crazyflie-suite" / "pid_flown" / "log03"
    spec = f"tinysnn:{shared_data / 'tinysnn' / 'model_v2.pt'}"
    assert main(["replay", "--model", spec, "--log", str(log), "--out", str(out)]) == 0
    assert_same_bytes(out, shared_data / "tinysnn" / "golden_pid_flown_log03.csv")


def test_replay_speed_and_the_imported_constants(shared_data, tinysnn_params):
    ps = tinysnn_params.param_sets[0]
    assert [float(ps.pathway(t).gain) for t in "pid"] == [
        float(np.float32(0.89321)),
        float(np.float32(0.79808)),
        float(np.float32(1.84817)),
    ]
    assert float(ps.i.counter_bound[0]) == float(np.float32(833.333313)) and float(ps.d.tau) == float(
        np.float32(0.92)
    )
    assert tinysnn_params.rng_seed == 3833600303 and tinysnn_params.axis_mask == 0b011
    assert ps.d.w_out[0] > 0 > ps.d.w_out[1] and ps.d.w_out[80] < 0 < ps.d.w_out[81]  # slow half flipped
    model = resolve_model(f"tinysnn:{shared_data / 'tinysnn' / 'model_v2.pt'}")
    inputs = load_replay_inputs(shared_data / "crazyflie-suite" / "snn_flown" / "log07")
    started = time.perf_counter()
    terms = replay_terms(model, inputs)
    elapsed = time.perf_counter() - started
    assert terms.shape == (13532, 3, 3)
    assert elapsed < 10.0, f"replay of 13532 steps took {elapsed:.1f} s"
