"""The exported graph: nir.read loads it, node types and counts per axis, wiring, parameters, metadata."""

from __future__ import annotations

from collections import Counter

import nir
import numpy as np
import pytest

from training.nir import mapping
from training.nir.export import PATHWAY_NODES, build_graph
from training.snn.params import AXES, TERMS

PATHWAY_COUNTS = {"Input": 1, "Linear": 2, "CubaLIF": 1, "LI": 1, "Scale": 2, "Output": 1}


def node_counts_per_axis(graph):
    counts = {}
    for node in graph.nodes.values():
        if isinstance(node, nir.NIRGraph):
            axis = node.metadata["axis"]
            counts.setdefault(axis, Counter()).update(type(n).__name__ for n in node.nodes.values())
    return counts


@pytest.mark.parametrize("which", ["default", "tinysnn"])
def test_nir_read_loads_the_export(which, request):
    params = request.getfixturevalue(f"{which}_params")
    graph = nir.read(request.getfixturevalue(f"{which}_file"))
    axes = [AXES[a] for a in params.active_axes()]
    assert graph.metadata["axes"] == ",".join(axes)
    assert float(graph.metadata["dt"]) == mapping.DT_S
    counts = node_counts_per_axis(graph)
    assert sorted(counts) == sorted(axes)
    for axis in axes:
        assert counts[axis] == Counter({k: 3 * v for k, v in PATHWAY_COUNTS.items()})
        for term in TERMS:
            assert isinstance(graph.nodes[f"{axis}_{term}_spikes"], nir.Input)
            assert isinstance(graph.nodes[f"{axis}_{term}_term"], nir.Output)
            assert (f"{axis}_{term}_spikes", f"{axis}_{term}") in graph.edges
            sub = graph.nodes[f"{axis}_{term}"]
            assert sorted(map(tuple, sub.edges)) == sorted(
                zip(PATHWAY_NODES[:-1], PATHWAY_NODES[1:], strict=True)
            )


def test_weights_wire_as_the_network(tinysnn_params, tinysnn_file):
    graph = nir.read(tinysnn_file)
    pset = tinysnn_params.for_axis(0)
    for term in TERMS:
        sub, pw = graph.nodes[f"roll_{term}"], pset.pathway(term)
        weight = sub.nodes["w_in"].weight
        assert weight.dtype == np.float32
        nonzeros = np.count_nonzero(weight, axis=1)
        assert np.all(nonzeros == (2 if term == "i" else 1)), term
        np.testing.assert_array_equal(np.diag(weight), pw.w_in)
        if term == "i":
            np.testing.assert_array_equal(weight[np.arange(80), np.arange(80) ^ 1], pw.w_in)
        assert sub.nodes["w_out"].weight.tobytes() == pw.w_out.tobytes()
        lif = sub.nodes["lif"]
        assert lif.v_threshold.tobytes() == pw.theta0.tobytes()
        assert mapping.decay_from_tau(lif.tau_mem).tobytes() == pw.decay_v.tobytes()
        adaptation = lif.metadata["threshold_adaptation"]
        assert bool(adaptation["active"]) == (term == "i")
        assert adaptation["thresh_add"].tobytes() == pw.thresh_add.tobytes()
        assert lif.metadata["reset"] == "subtract" and lif.metadata["threshold_comparison"] == ">="
        assert sub.nodes["gain"].scale[0] == pw.gain and sub.nodes["out_scale"].scale[0] == pw.out_scale
        assert sub.metadata["encoder"]["slope"].tobytes() == pw.enc_slope.tobytes()
    # D: one population; the slow half's output weights have the opposite sign pattern of the fast half
    w_out = graph.nodes["roll_d"].nodes["w_out"].weight[0]
    assert np.all(np.sign(w_out[:80:2]) == 1) and np.all(np.sign(w_out[80::2]) == -1)
    assert graph.nodes["roll_d"].metadata["encoder"]["input_kind"] == "measurement"


def test_only_running_axes_are_exported(tinysnn_params):
    graph = build_graph(tinysnn_params)
    assert not any(name.startswith("yaw") for name in graph.nodes)
    assert [n for n in graph.nodes if isinstance(graph.nodes[n], nir.NIRGraph)] == [
        f"{a}_{t}" for a in ("roll", "pitch") for t in TERMS
    ]


def test_bad_dt_is_refused(default_params):
    with pytest.raises(ValueError, match="dt must be"):
        build_graph(default_params, dt=0.0)


def test_metadata_only_on_nodes_that_older_nir_readers_accept(default_params):
    # nir 1.0.4 (Rockpool's and Sinabs' pin) has no metadata field on Input, Output, Linear or Scale
    graph = build_graph(default_params)
    for sub in (n for n in graph.nodes.values() if isinstance(n, nir.NIRGraph)):
        for name, node in sub.nodes.items():
            if not isinstance(node, (nir.CubaLIF, nir.LI)):
                assert node.metadata == {}, name
    assert all(n.metadata == {} for n in graph.nodes.values() if not isinstance(n, nir.NIRGraph))
