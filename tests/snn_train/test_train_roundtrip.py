import numpy as np
import pytest
import torch

from training.pid import DEFAULT_RATE_GAINS
from training.snn.blob import read_blob, write_blob
from training.snn.modules import SpikingRateController, init_from_pid
from training.snn.param_table import project_hard_ranges
from training.snn.params import ARRAY_FIELDS, TERMS, InputKind


def _same(a, b):
    assert a.axis_mask == b.axis_mask and a.axis_param_set == b.axis_param_set
    assert a.input_kind == b.input_kind and a.iwta_mask == b.iwta_mask
    for sa, sb in zip(a.param_sets, b.param_sets, strict=True):
        for t in TERMS:
            pa, pb = sa.pathway(t), sb.pathway(t)
            assert pa.input_scale == pb.input_scale
            assert (pa.tau, pa.gain, pa.out_scale) == (pb.tau, pb.gain, pb.out_scale)
            for name in ARRAY_FIELDS:
                assert np.array_equal(getattr(pa, name), getattr(pb, name)), (t, name)


def _trained_looking(axes=(0, 1, 2), **kw):
    model = SpikingRateController(axes=axes, **kw)
    init_from_pid(model, DEFAULT_RATE_GAINS, seed=4)
    with torch.no_grad():  # move every parameter off its tidy initial value
        g = torch.Generator().manual_seed(1)
        for p in model.parameters():
            p.mul_(1 + 0.1 * torch.rand(p.shape, generator=g, dtype=p.dtype))
    project_hard_ranges(model)
    return model


def test_to_params_from_params_round_trip():
    model = _trained_looking()
    params = model.to_params()
    assert params.n_units == (80, 80, 160)
    assert len(params.param_sets) == 3
    again = SpikingRateController.from_params(params).to_params()
    _same(params, again)


def test_round_trip_through_the_blob_and_same_outputs():
    model = _trained_looking(
        axes=(0, 2), input_kind=(InputKind.ERROR, InputKind.ERROR, InputKind.MEASUREMENT)
    )
    blob = write_blob(model.to_params())
    assert len(blob) == 64 + 2 * (3 * 24 + 36 * 320) + 4
    loaded = SpikingRateController.from_params(read_blob(blob))
    assert loaded.axes == (0, 2)
    _same(model.to_params(), loaded.to_params())
    inputs = torch.randn(50, 2, 2) * 40
    with torch.no_grad():
        a, _ = model(inputs, inputs * 0.5, generator=torch.Generator().manual_seed(9))
        b, _ = loaded(inputs, inputs * 0.5, generator=torch.Generator().manual_seed(9))
    assert torch.equal(a, b)


def test_untied_arrays_are_refused():
    params = _trained_looking().to_params()
    p = params.param_sets[0].p
    w_in = p.w_in.copy()
    w_in[1] += 0.5
    from dataclasses import replace

    bad_set = replace(params.param_sets[0], p=replace(p, w_in=w_in))
    bad = replace(params, param_sets=(bad_set, *params.param_sets[1:]))
    with pytest.raises(ValueError, match="roll P: w_in of pair 0"):
        SpikingRateController.from_params(bad)


def test_the_authors_network_imports_exactly(shared_data):
    from training.tinysnn import import_tinysnn

    params = import_tinysnn(shared_data / "tinysnn" / "model_v2.pt")
    model = SpikingRateController.from_params(params)
    assert model.axes == (0, 1) and model.input_kind[2] == InputKind.MEASUREMENT
    exported = model.to_params()
    for index in range(2):  # roll and pitch shared one set; here each axis holds its own copy
        for t in TERMS:
            mine, theirs = exported.param_sets[index].pathway(t), params.param_sets[0].pathway(t)
            assert mine.input_scale == theirs.input_scale
            for name in ARRAY_FIELDS:
                assert np.array_equal(getattr(mine, name), getattr(theirs, name)), (t, name)
