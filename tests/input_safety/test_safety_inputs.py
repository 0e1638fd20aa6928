"""Issue #18, findings 5, 7, 8 (inputs) and 9: every input confined, bounded and a regular file."""

from __future__ import annotations

import io
import json
import os
import struct
import zipfile

import numpy as np
import pytest
from input_safety_helpers import make_fifo, run_cli, write_small_usdlog

from neurocf_common.errors import UserFacingError
from neurocf_common.files import confined, read_input_bytes, read_input_text
from training.data.dataset import CHUNK_FILE, MANIFEST_NAME, open_dataset

TIMEOUT_S = 20.0


@pytest.fixture
def dataset(tmp_path):
    assert (
        run_cli(["dataset", "synth", "--out", tmp_path / "s", "--flights", "1", "--duration", "3"]).code == 0
    )
    return tmp_path / "s" / "flight_000"


def _edit_manifest(path, **changes):
    manifest = json.loads((path / MANIFEST_NAME).read_text())
    for key, value in changes.items():
        if value is None:
            manifest.pop(key, None)
        else:
            manifest[key] = value
    (path / MANIFEST_NAME).write_text(json.dumps(manifest))
    return manifest


def _one_line_error(result, code=2):
    assert result.code == code, (result.code, result.err, result.exception)
    assert not result.traceback_shown
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.err
    return lines[0]


# ------------------------------------------------------------------------------ confinement (finding 5)


@pytest.mark.parametrize("target", ["/etc/passwd", "../outside.chunks", "sub/../../outside.chunks"])
def test_chunk_file_outside_the_dataset_is_refused_unread(dataset, tmp_path, target):
    (tmp_path / "s" / "outside.chunks").write_bytes(b"SECRET-BYTES" * 10)
    _edit_manifest(dataset, chunk_file=target)
    for command in (["dataset", "info", dataset], ["dataset", "info", dataset, "--recover"]):
        line = _one_line_error(run_cli(command, TIMEOUT_S))
        assert "outside the directory" in line
        assert "root:" not in line and "SECRET" not in line


def test_chunk_file_symlinked_out_of_the_dataset_is_refused(dataset, tmp_path):
    (tmp_path / "elsewhere").write_bytes((dataset / CHUNK_FILE).read_bytes())
    (dataset / CHUNK_FILE).unlink()
    (dataset / CHUNK_FILE).symlink_to(tmp_path / "elsewhere")
    result = run_cli(["dataset", "verify", dataset], TIMEOUT_S)
    assert result.code == 1 and "leads outside" in result.err and not result.traceback_shown
    assert "leads outside" in _one_line_error(run_cli(["dataset", "info", dataset], TIMEOUT_S))


def test_confined_accepts_a_plain_name_inside(tmp_path):
    assert confined(tmp_path, "samples.chunks", "x") == tmp_path / "samples.chunks"
    with pytest.raises(UserFacingError, match="not a file name"):
        confined(tmp_path, 5, "x")


# ----------------------------------------------------------------------- special files (findings 5, 7)


def test_dev_zero_and_a_fifo_as_the_chunk_file_are_refused_without_reading(dataset):
    (dataset / CHUNK_FILE).unlink()
    (dataset / CHUNK_FILE).symlink_to("/dev/zero")
    assert "leads outside" in _one_line_error(run_cli(["dataset", "info", dataset, "--recover"], TIMEOUT_S))
    (dataset / CHUNK_FILE).unlink()
    make_fifo(dataset / CHUNK_FILE)
    line = _one_line_error(run_cli(["dataset", "info", dataset, "--recover"], TIMEOUT_S))
    assert "FIFO" in line


def test_chunk_file_as_a_directory_or_a_symlink_loop(dataset):
    (dataset / CHUNK_FILE).unlink()
    (dataset / CHUNK_FILE).mkdir()
    assert "a directory" in _one_line_error(run_cli(["dataset", "info", dataset], TIMEOUT_S))
    assert "a directory" in _one_line_error(run_cli(["dataset", "repair", dataset], TIMEOUT_S))
    (dataset / CHUNK_FILE).rmdir()
    os.symlink(CHUNK_FILE, dataset / CHUNK_FILE)  # points at itself
    assert "symlink loop" in _one_line_error(run_cli(["dataset", "info", dataset], TIMEOUT_S))


def test_import_usd_refuses_dev_zero_and_a_fifo_without_hanging(tmp_path):
    fifo = make_fifo(tmp_path / "log.fifo")
    result = run_cli(["import-usd", "--out", tmp_path / "o", "/dev/zero", fifo], TIMEOUT_S)
    assert result.code == 1 and not result.timed_out and not result.traceback_shown
    assert "character device" in result.err and "FIFO" in result.err
    assert not any((tmp_path / "o").iterdir()) if (tmp_path / "o").exists() else True


def test_train_data_directory_with_a_fifo_is_refused_without_hanging(tmp_path):
    folder = tmp_path / "flights"
    folder.mkdir()
    make_fifo(folder / "log00")
    result = run_cli(["train", "--data", folder, "--out", tmp_path / "m", "--epochs", "1"], TIMEOUT_S)
    assert "FIFO" in _one_line_error(result)


def test_read_input_bytes_bounds_what_it_reads(tmp_path):
    big = tmp_path / "big"
    big.write_bytes(b"x" * 2048)
    with pytest.raises(UserFacingError, match="more than a thing can be"):
        read_input_bytes(big, "a thing", 1024)
    assert read_input_bytes(big, "a thing", 2048) == b"x" * 2048


# ------------------------------------------------------------------------------ manifest values (8)


@pytest.mark.parametrize("rate", ["500", 0, -1, float("nan"), float("inf"), True, None])
def test_rate_hz_must_be_a_positive_finite_number(dataset, rate):
    text = (dataset / MANIFEST_NAME).read_text()
    manifest = json.loads(text)
    manifest["rate_hz"] = rate
    (dataset / MANIFEST_NAME).write_text(json.dumps(manifest))  # NaN/Infinity written as JSON extensions
    for recover in ([], ["--recover"]):
        line = _one_line_error(run_cli(["dataset", "info", dataset, *recover], TIMEOUT_S))
        assert "rate_hz" in line or "not valid JSON" in line


def test_recover_without_timestamp_us_is_refused(dataset):
    manifest = json.loads((dataset / MANIFEST_NAME).read_text())
    manifest["channels"] = [c for c in manifest["channels"] if c["name"] != "timestamp_us"]
    manifest["complete"] = False
    (dataset / MANIFEST_NAME).write_text(json.dumps(manifest))
    assert "timestamp_us" in _one_line_error(run_cli(["dataset", "info", dataset, "--recover"], TIMEOUT_S))


# ---------------------------------------------------------------------------- text configs (8, 9)


def test_utf16_and_binary_log_configs_are_refused_in_one_line(tmp_path):
    from groundstation.telemetry.log_config import load_config

    text = "name: x\nperiod_ms: 10\nvariables: [gyro.x]\n"
    (tmp_path / "u16.yaml").write_bytes(text.encode("utf-16"))
    (tmp_path / "bin.yaml").write_bytes(b"name: x\n\x00\x01\x02\xff")
    with pytest.raises(UserFacingError, match="UTF-16"):
        load_config(tmp_path / "u16.yaml")
    with pytest.raises(UserFacingError, match="binary"):
        load_config(tmp_path / "bin.yaml")
    with pytest.raises(UserFacingError, match="not UTF-8"):
        read_input_text(_write(tmp_path / "latin1.yaml", "name: caf\xe9".encode("latin-1")), "a config")


def _write(path, data):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("value", ['"no"', '"false"', "0", '"yes"'])
def test_optional_in_a_log_config_must_be_a_boolean(tmp_path, value):
    from groundstation.telemetry.log_config import load_config

    path = tmp_path / "c.yaml"
    path.write_text(f"name: c\nperiod_ms: 10\nvariables:\n  - {{name: gyro.x, optional: {value}}}\n")
    with pytest.raises(UserFacingError, match="'optional' must be true or false"):
        load_config(path)
    path.write_text("name: c\nperiod_ms: 10\nvariables:\n  - {name: gyro.x, optional: no}\n")
    assert load_config(path).variables[0].optional is False  # YAML's own boolean still reads


def test_recipe_numbers_must_be_typed(tmp_path):
    from training.recipes.recipe import synthetic_data

    with pytest.raises(UserFacingError, match="integers"):
        synthetic_data({"seed": "1", "n_flights": 1, "duration_s": 3.0, "kind": "mixed"}, (0,), "r")
    with pytest.raises(UserFacingError, match="integers"):
        synthetic_data({"seed": 1, "n_flights": True, "duration_s": 3.0, "kind": "mixed"}, (0,), "r")


# ---------------------------------------------------------------------------------- synth (7, 8)


@pytest.mark.parametrize("duration", ["1e7", "inf", "nan", "-5", "1"])
def test_synth_duration_has_a_ceiling(tmp_path, duration):
    result = run_cli(["dataset", "synth", "--out", tmp_path / "s", "--duration", duration], TIMEOUT_S)
    assert "--duration" in _one_line_error(result)
    assert not (tmp_path / "s").exists()


# ------------------------------------------------------------------------------- archives (7, 8)


def _state_dict_pt(path, **replace):
    """A real torch zip checkpoint holding a state dict shaped like the authors' model_v2."""
    import torch

    from training.tinysnn import REQUIRED_KEYS

    state = {}
    for key in REQUIRED_KEYS:
        if key.endswith("_gain") or key.endswith("out.neuron.leak_v"):
            shape = (1,)
        elif key == "derivative.deriv_output_weights" or ".l1." in key or ".l2." in key:
            shape = (80,)
        else:
            shape = (40,)
        state[key] = torch.full(shape, 0.5)
    state.update(replace)
    torch.save(state, path)
    return path


def test_a_valid_state_dict_imports(tmp_path):
    path = _state_dict_pt(tmp_path / "model.pt")
    result = run_cli(["import-tinysnn", path, "--out", tmp_path / "m"], TIMEOUT_S)
    assert result.code == 0, result.err


def test_a_zip_bomb_tinysnn_is_refused_from_its_directory(tmp_path):
    bomb = tmp_path / "bomb.pt"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("archive/data.pkl", b"\x80\x02}q\x00.")
        for k in range(3):  # 3 x 100 MiB of zeros in ~300 KiB
            archive.writestr(f"archive/data/{k}", bytes(100 << 20))
    assert bomb.stat().st_size < 1 << 20
    line = _one_line_error(run_cli(["import-tinysnn", bomb, "--out", tmp_path / "m"], TIMEOUT_S))
    assert "inflates to 300.0 MiB" in line
    line = _one_line_error(run_cli(["evaluate", "--model", f"tinysnn:{bomb}", "--data", bomb], TIMEOUT_S))
    assert "inflates" in line


def test_a_lying_entry_size_is_bounded_by_its_declared_size(tmp_path):
    from training.tinysnn import read_state_dict

    good = _state_dict_pt(tmp_path / "good.pt").read_bytes()
    # flip a byte inside the stored data: the zip CRC check fails on read
    archive = zipfile.ZipFile(io.BytesIO(good))
    info = next(i for i in archive.infolist() if i.filename.endswith("data/0"))
    damaged = bytearray(good)
    name_length, extra_length = struct.unpack_from("<HH", good, info.header_offset + 26)  # local header
    damaged[info.header_offset + 30 + name_length + extra_length + 3] ^= 0xFF
    (tmp_path / "crc.pt").write_bytes(bytes(damaged))
    with pytest.raises(UserFacingError, match="cannot read the state dict"):
        read_state_dict(tmp_path / "crc.pt")


def test_a_pickle_calling_allowed_functions_with_wrong_arguments(tmp_path):
    import pickle

    class Call:
        def __reduce__(self):
            from collections import OrderedDict

            return (OrderedDict, (1, 2, 3))  # an allowed global, called wrongly

    path = tmp_path / "wrong.pt"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("archive/data.pkl", pickle.dumps(Call(), protocol=2))
    line = _one_line_error(run_cli(["import-tinysnn", path, "--out", tmp_path / "m"], TIMEOUT_S))
    assert "TypeError" in line


def test_a_corrupt_pt_in_deck_upload_is_one_line(tmp_path):
    (tmp_path / "bad.pt").write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    result = run_cli(["deck", "upload", f"tinysnn:{tmp_path / 'bad.pt'}"], TIMEOUT_S)
    assert "not a PyTorch zip checkpoint" in _one_line_error(result)


# ------------------------------------------------------------------------------------- NIR (9)


def test_import_nir_refuses_nan_weights(tmp_path):
    import nir

    from neurocf_common.paths import DEFAULT_MODEL
    from training.models import resolve_model
    from training.nir.export import build_graph

    graph = build_graph(resolve_model(str(DEFAULT_MODEL)).params)
    weight = np.array(graph.nodes["roll_p"].nodes["w_in"].weight)
    weight[0, 0] = np.nan
    graph.nodes["roll_p"].nodes["w_in"].weight = weight.astype(np.float32)
    nir.write(tmp_path / "nan.nir", graph)
    line = _one_line_error(run_cli(["import-nir", tmp_path / "nan.nir", "--out", tmp_path / "m"], TIMEOUT_S))
    assert "NaN" in line
    assert not (tmp_path / "m" / "weights.snnw").exists()


# ----------------------------------------------------------------------------------- replay (9)


def test_replay_out_equal_to_log_is_refused_and_the_log_kept(tmp_path):
    log = write_small_usdlog(tmp_path / "log00")
    before = log.read_bytes()
    line = _one_line_error(run_cli(["replay", "--model", "pid", "--log", log, "--out", log], TIMEOUT_S))
    assert "is the log being replayed" in line
    link = tmp_path / "alias"
    link.symlink_to(log)
    _one_line_error(run_cli(["replay", "--model", "pid", "--log", log, "--out", link], TIMEOUT_S))
    assert log.read_bytes() == before
    ok = run_cli(["replay", "--model", "pid", "--log", log, "--out", tmp_path / "r.csv"], TIMEOUT_S)
    assert ok.code == 0, ok.err


def test_a_fresh_import_still_reads(tmp_path):
    log = write_small_usdlog(tmp_path / "log01")
    result = run_cli(["import-usd", "--out", tmp_path / "o", log], TIMEOUT_S)
    assert result.code == 0, result.err
    (dataset,) = (tmp_path / "o").iterdir()
    assert open_dataset(dataset).n_samples == 600
    assert not [p for p in (tmp_path / "o").iterdir() if p.name.startswith(".")]  # no staging left
