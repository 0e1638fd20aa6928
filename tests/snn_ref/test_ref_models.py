"""Model directories, the --model grammar, and the export command."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from groundstation.cli import main
from neurocf_common.errors import UserFacingError
from training.models import (
    CHECKPOINT_FILE,
    load_model_dir,
    parse_pid_spec,
    resolve_model,
    write_model_dir,
)
from training.pid import DEFAULT_RATE_GAINS, rate_pid_terms
from training.snn.blob import read_blob, write_blob


@pytest.fixture
def model_dir(tmp_path, make_params):
    training = {"seed": 7, "config": {"epochs": 3}, "validation_losses": [0.5, 0.25]}
    write_model_dir(tmp_path / "m", make_params(seed=1), "test-model", training=training)
    return tmp_path / "m"


def test_model_directory_round_trip_and_id(model_dir, make_params):
    model = load_model_dir(model_dir)
    meta_bytes = (model_dir / "model.json").read_bytes()
    assert model.params.model_id == hashlib.sha256(meta_bytes).digest()[:16]
    assert model.name == "test-model" and model.meta["training"]["seed"] == 7
    assert model.meta["settings"]["axes"] == ["roll", "pitch", "yaw"]
    assert model.meta["settings"]["n_units"] == {"p": 8, "i": 8, "d": 16}
    assert model.checkpoint is None
    (model_dir / CHECKPOINT_FILE).write_bytes(b"x")
    assert load_model_dir(model_dir).checkpoint == model_dir / CHECKPOINT_FILE
    original = make_params(seed=1)
    np.testing.assert_array_equal(model.params.param_sets[2].d.w_out, original.param_sets[2].d.w_out)


def test_a_replaced_model_json_is_detected(model_dir):
    meta = json.loads((model_dir / "model.json").read_text())
    meta["name"] = "renamed"
    (model_dir / "model.json").write_text(json.dumps(meta))
    with pytest.raises(UserFacingError, match="belongs to another model.json"):
        load_model_dir(model_dir)


def test_existing_models_are_not_overwritten(model_dir, make_params):
    before = (model_dir / "weights.snnw").read_bytes()
    with pytest.raises(UserFacingError, match="already holds a model"):
        write_model_dir(model_dir, make_params(seed=2), "other")
    assert (model_dir / "weights.snnw").read_bytes() == before
    write_model_dir(model_dir, make_params(seed=2), "other", overwrite=True)
    assert load_model_dir(model_dir).name == "other"


def test_bad_model_directories(tmp_path, model_dir):
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserFacingError, match="has no model.json"):
        resolve_model(str(tmp_path / "empty"))
    (model_dir / "model.json").write_text("{not json")
    with pytest.raises(UserFacingError, match="not valid JSON"):
        load_model_dir(model_dir)


def test_the_model_grammar(tmp_path, model_dir, make_params):
    from_dir = resolve_model(str(model_dir))
    assert from_dir.kind == "snn" and from_dir.name == "test-model"
    blob_path = tmp_path / "w.snnw"
    blob_path.write_bytes(write_blob(make_params(seed=1)))
    from_blob = resolve_model(str(blob_path))
    assert from_blob.kind == "snn" and from_blob.name == "w"
    pid = resolve_model("pid")
    assert pid.kind == "pid" and pid.params is None and pid.pid_gains["roll"] == DEFAULT_RATE_GAINS["roll"]
    tuned = resolve_model("pid:kp=100,ki=0,kd=1.5,ilimit=10")
    assert (tuned.pid_gains["pitch"].kp, tuned.pid_gains["pitch"].ki, tuned.pid_gains["roll"].i_limit) == (
        100.0,
        0.0,
        10.0,
    )
    assert tuned.pid_gains["yaw"] == DEFAULT_RATE_GAINS["yaw"]
    for bad in ("foo", "", str(tmp_path / "missing.snnw")):
        with pytest.raises(UserFacingError, match="is not a model.*expected a model directory, a .snnw blob"):
            resolve_model(bad)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(UserFacingError, match="not a weight blob"):
        resolve_model(str(text))
    with pytest.raises(UserFacingError, match="bad PID gain"):
        parse_pid_spec("pid:kq=1")
    with pytest.raises(UserFacingError, match="must be a number"):
        parse_pid_spec("pid:kp=fast")
    with pytest.raises(UserFacingError, match="no such file"):
        resolve_model(f"tinysnn:{tmp_path / 'nope.pt'}")


def test_open_loop_runs(make_inputs, model_dir):
    setpoint, measured = make_inputs(100)
    armed = np.ones(100, bool)
    armed[:10] = False
    pid_terms = resolve_model("pid").run_open_loop(setpoint, measured, armed)
    gyro = np.stack([measured[:, 0], -measured[:, 1], measured[:, 2]], axis=1)
    expected = rate_pid_terms(setpoint, gyro, DEFAULT_RATE_GAINS, reset_mask=~armed)
    assert pid_terms.shape == (100, 3, 3)
    np.testing.assert_array_equal(pid_terms[:, :, 0], expected["p"])
    np.testing.assert_array_equal(pid_terms[:, :, 1], expected["i"])
    snn_terms = resolve_model(str(model_dir)).run_open_loop(setpoint, measured, armed)
    assert snn_terms.shape == (100, 3, 3) and snn_terms.dtype == np.float32 and np.any(snn_terms != 0)


def test_export_blob_and_header(model_dir, tmp_path, capsys):
    out = tmp_path / "export.snnw"
    assert main(["export", str(model_dir), "--out", str(out)]) == 0
    assert out.read_bytes() == (model_dir / "weights.snnw").read_bytes()
    header = tmp_path / "default.h"
    assert main(["export", str(model_dir), "--out", str(header), "--format", "c-header"]) == 0
    text = header.read_text()
    assert "#define SNN_DEFAULT_BLOB_UNITS_D 16" in text and "static const uint8_t snn_default_blob[" in text
    assert main(["export", "pid", "--out", str(tmp_path / "x")]) == 2
    assert "the PID has no weights" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_errors_are_one_line_and_lose_nothing(tmp_path, capsys, make_params):
    out = tmp_path / "keep.csv"
    out.write_text("precious\n")
    assert main(["replay", "--model", "foo", "--log", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "'foo' is not a model" in capsys.readouterr().err
    assert out.read_text() == "precious\n"
    corrupt = tmp_path / "bad.snnw"
    data = bytearray(write_blob(make_params()))
    data[100] ^= 0xFF
    corrupt.write_bytes(bytes(data))
    assert main(["export", str(corrupt), "--out", str(tmp_path / "y.snnw")]) == 2
    assert "CRC32 mismatch" in capsys.readouterr().err


def test_import_tinysnn_refuses_a_non_checkpoint(tmp_path, capsys):
    fake = tmp_path / "model.pt"
    fake.write_bytes(b"not a zip")
    assert main(["import-tinysnn", str(fake), "--out", str(tmp_path / "m")]) == 2
    assert "not a PyTorch zip checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_import_tinysnn_cli_and_blob(shared_data, tmp_path, tinysnn_params):
    out = tmp_path / "tiny"
    assert main(["import-tinysnn", str(shared_data / "tinysnn" / "model_v2.pt"), "--out", str(out)]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["source"]["sha256"] == "da2e04b341feb51087eebdb8d33c16b3d2f2385d460b9361c88a1caefb6b626f"
    params = read_blob((out / "weights.snnw").read_bytes())
    assert write_blob(params)[64:-4] == write_blob(tinysnn_params)[64:-4]  # only model_id (and CRC) differ
    assert main(["import-tinysnn", str(shared_data / "tinysnn" / "model_v2.pt"), "--out", str(out)]) == 2
