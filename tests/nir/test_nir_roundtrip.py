"""import-nir reads our exports back: bit-equal parameters, the same outputs, the same graph; bad files are
refused with the file and the rule named."""

from __future__ import annotations

import argparse
import hashlib
from dataclasses import replace

import h5py
import nir
import numpy as np
import pytest

from groundstation.cli import nir_cmds
from training.models import load_model_dir
from training.nir import GraphError, build_graph, export_nir, graph_to_params, import_nir
from training.nir.export import graph_digest
from training.snn.blob import write_blob
from training.snn.params import InputKind, NetworkParams, ParamSet
from training.snn.reference import ReferenceNetwork


@pytest.mark.parametrize("which", ["default", "tinysnn"])
def test_import_restores_bit_equal_parameters_and_outputs(which, request):
    params = request.getfixturevalue(f"{which}_params")
    back = import_nir(request.getfixturevalue(f"{which}_file"))
    assert write_blob(back) == write_blob(params)  # every f32 array, scalar and setting, bit for bit
    rng = np.random.default_rng(3)
    setpoint = rng.normal(0, 40, (300, 3)).astype(np.float32)
    measured = (setpoint + rng.normal(0, 10, (300, 3))).astype(np.float32)
    a = ReferenceNetwork(params).run(setpoint, measured).terms
    b = ReferenceNetwork(back).run(setpoint, measured).terms
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("which", ["default", "tinysnn"])
def test_export_import_export_gives_the_same_graph(which, request, tmp_path):
    path = request.getfixturevalue(f"{which}_file")
    again = tmp_path / "again.nir"
    export_nir(import_nir(path), again)
    assert graph_digest(nir.read(again)) == graph_digest(nir.read(path))
    assert graph_digest(build_graph(request.getfixturevalue(f"{which}_params"))) == graph_digest(
        nir.read(path)
    )


def test_a_graph_at_another_dt_imports_to_the_same_parameters(tinysnn_params, tmp_path):
    export_nir(tinysnn_params, tmp_path / "fine.nir", dt=1e-4)
    assert write_blob(import_nir(tmp_path / "fine.nir")) == write_blob(tinysnn_params)


def test_unusual_settings_round_trip(default_params):
    sets = default_params.param_sets
    tiny_decay = replace(sets[1].p, decay_i=np.where(np.arange(80) % 2, 3e-12, 0.0).astype(np.float32))
    params = replace(
        default_params,
        param_sets=(sets[0], ParamSet(tiny_decay, sets[1].i, sets[1].d)),
        axis_param_set=(1, 0, 1),
        axis_mask=0b111,
        iwta_mask=0b011,
        input_kind=(InputKind.MEASUREMENT, InputKind.ERROR, InputKind.MEASUREMENT),
        param_decimals=6,
        model_id=bytes(range(16)),
    )
    assert isinstance(params, NetworkParams)
    assert write_blob(graph_to_params(build_graph(params))) == write_blob(params)
    # a parameter set no running axis uses is not in the graph: the import numbers the others in order
    pitch_off = replace(params, axis_mask=0b101)
    back = graph_to_params(build_graph(pitch_off))
    assert len(back.param_sets) == 1 and back.axis_param_set[0] == back.axis_param_set[2] == 0
    rng = np.random.default_rng(4)
    setpoint = rng.normal(0, 40, (200, 3)).astype(np.float32)
    measured = rng.normal(0, 40, (200, 3)).astype(np.float32)
    a = ReferenceNetwork(pitch_off).run(setpoint, measured).terms
    assert a.tobytes() == ReferenceNetwork(back).run(setpoint, measured).terms.tobytes()


def run_cli(argv):
    parser = argparse.ArgumentParser()
    nir_cmds.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.handler(args)


def test_cli_import_nir_writes_a_model_directory(tinysnn_params, tinysnn_file, tmp_path, capsys):
    out = tmp_path / "model"
    assert run_cli(["import-nir", str(tinysnn_file), "--out", str(out)]) == 0
    model = load_model_dir(out)
    assert model.meta["source"]["kind"] == "nir"
    assert model.meta["source"]["sha256"] == hashlib.sha256(tinysnn_file.read_bytes()).hexdigest()
    assert write_blob(replace(model.params, model_id=tinysnn_params.model_id)) == write_blob(tinysnn_params)
    assert "wrote model" in capsys.readouterr().out


def test_not_a_nir_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.nir"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(GraphError, match="bad.nir: not a readable NIR file"):
        import_nir(bad)
    with pytest.raises(GraphError, match="no such file"):
        import_nir(tmp_path / "missing.nir")


def test_a_foreign_nir_graph_is_refused(tmp_path):
    path = tmp_path / "foreign.nir"
    nir.write(path, nir.NIRGraph.from_list(nir.Linear(np.eye(3, dtype=np.float32))))
    with pytest.raises(GraphError, match="not an export of this project's network"):
        import_nir(path)


def tampered(path, tmp_path, dataset: str, change):
    copy = tmp_path / "tampered.nir"
    copy.write_bytes(path.read_bytes())
    with h5py.File(copy, "r+") as f:
        data = f[dataset][()]
        f[dataset][...] = change(data)
    return copy


def test_a_weight_off_the_network_structure_is_refused(tinysnn_file, tmp_path):
    def add_off_diagonal(w):
        w[0, 5] = 0.25
        return w

    copy = tampered(tinysnn_file, tmp_path, "node/nodes/roll_p/nodes/w_in/weight", add_off_diagonal)
    with pytest.raises(GraphError, match=r"roll_p/w_in: weight\[0, 5\] breaks the diagonal structure"):
        import_nir(copy)


def test_a_time_constant_that_disagrees_with_its_decay_is_refused(tinysnn_file, tmp_path):
    copy = tampered(tinysnn_file, tmp_path, "node/nodes/pitch_d/nodes/lif/tau_mem", lambda t: t * 1.01)
    with pytest.raises(GraphError, match="pitch_d/lif"):
        import_nir(copy)
