"""The reference inference as a whole: step == run, purity, blocks, reset, layout and draw order."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from training.snn import reference
from training.snn.params import RngKind
from training.snn.reference import ReferenceNetwork
from training.snn.rng import CtrHashState, ctrhash_uniforms


def test_step_by_step_equals_one_run(make_params, make_inputs):
    for kind in (RngKind.CTRHASH32, RngKind.MT19937):
        params = make_params(seed=4, rng_kind=kind)
        net = ReferenceNetwork(params)
        setpoint, measured = make_inputs(60, seed=1)
        armed = np.ones(60, bool)
        armed[25] = False
        whole = net.run(setpoint, measured, armed, keep_spikes=True)
        state = net.initial_state()
        for k in range(60):
            terms, state, one = net.step(state, setpoint[k], measured[k], bool(armed[k]))
            assert np.array_equal(terms, whole.terms[k])
            assert np.array_equal(one.hid[0], whole.hid[k]) and np.array_equal(one.enc[0], whole.enc[k])
        assert np.array_equal(state.v, whole.final_state.v) and state.rng == whole.final_state.rng


def test_step_does_not_modify_its_input_state(make_params, make_inputs):
    net = ReferenceNetwork(make_params(seed=2))
    setpoint, measured = make_inputs(5)
    state = net.run(setpoint, measured).final_state
    copies = {k: getattr(state, k).copy() for k in ("c", "v", "t", "theta", "s", "y")}
    net.step(state, setpoint[0], measured[0])
    for key, value in copies.items():
        assert np.array_equal(getattr(state, key), value), key


def test_blocks_do_not_change_the_result(make_params, make_inputs, monkeypatch):
    params = make_params(seed=6)
    setpoint, measured = make_inputs(700, seed=2)
    whole = reference.run(params, setpoint, measured)
    monkeypatch.setattr(reference, "BLOCK_STEPS", 97)
    blocked = reference.run(params, setpoint, measured)
    assert np.array_equal(whole.terms, blocked.terms) and np.array_equal(whole.li, blocked.li)
    assert blocked.final_state.rng == whole.final_state.rng == CtrHashState(params.rng_seed, 700)


def test_reset_zeroes_the_state_and_keeps_the_generator(make_params, make_inputs):
    params = make_params(seed=8)
    net = ReferenceNetwork(params)
    setpoint, measured = make_inputs(300, seed=3)
    armed = np.ones(300, bool)
    armed[120] = False
    run = net.run(setpoint, measured, armed)
    # from step 120 on, the run is a fresh network whose generator has advanced 120 steps, fed u = 0
    resumed_state = replace(net.initial_state(), rng=CtrHashState(params.rng_seed, 120))
    zero_in = np.zeros((1, 3), np.float32)
    first = net.run_from(resumed_state, zero_in, zero_in)
    assert np.array_equal(first.terms[0], run.terms[120])
    rest = net.run_from(first.final_state, setpoint[121:], measured[121:])
    assert np.array_equal(rest.terms, run.terms[121:])
    # ... and not a re-seeded one
    fresh = net.run_from(net.initial_state(), zero_in, zero_in)
    assert not np.array_equal(fresh.terms[0], run.terms[120])


def test_inactive_axes_give_zero_terms_and_draw_nothing(make_params, make_inputs):
    params = make_params(seed=9, axis_mask=0b011, n_sets=1)
    net = ReferenceNetwork(params)
    assert net.draws_per_step == 2 * sum(params.n_units)
    setpoint, measured = make_inputs(50)
    trace = net.run(setpoint, measured, keep_spikes=True)
    assert np.all(trace.terms[:, 2] == 0) and np.any(trace.terms[:, :2] != 0)
    with pytest.raises(KeyError):
        trace.spikes("hid", 2, 0)


def test_encoder_draws_follow_the_documented_order(make_params, make_inputs):
    """Encoder unit j of pathway (axis, term) at step s uses draw n·s + offset(axis, term) + j."""
    params = make_params(seed=10)
    net = ReferenceNetwork(params)
    setpoint, measured = make_inputs(3)
    trace = net.run(setpoint, measured, keep_spikes=True)
    uniforms = ctrhash_uniforms(params.rng_seed, np.arange(3, dtype=np.uint64), net.draws_per_step)
    offset = 0
    for axis in range(3):
        pset = params.for_axis(axis)
        for term, name in enumerate("pid"):
            pw = pset.pathway(name)
            error = (setpoint[:, axis] - measured[:, axis]).astype(np.float32)
            u = measured[:, axis] if name == "d" else error
            x = (u.astype(np.float64) * pw.input_scale).astype(np.float32)
            tuned = (pw.enc_slope[None, :] * x[:, None]).astype(np.float32) + pw.enc_offset[None, :]
            expected = tuned > uniforms[:, offset : offset + pw.n_units]
            assert np.array_equal(trace.spikes("enc", axis, term), expected), (axis, name)
            assert np.array_equal(trace.enc_count[:, axis, term], expected.sum(axis=1))
            offset += pw.n_units
    assert offset == net.draws_per_step


def test_counts_match_the_trains_and_state_view(make_params, make_inputs):
    params = make_params(seed=11)
    setpoint, measured = make_inputs(80)
    trace = reference.run(params, setpoint, measured, keep_spikes=True)
    for axis in range(3):
        for term in range(3):
            assert np.array_equal(trace.hid_count[:, axis, term], trace.spikes("hid", axis, term).sum(axis=1))
    view = trace.final_state.pathway(trace.layout, 1, 2)
    assert view["y"] == trace.li[-1, 1, 2]
    assert np.array_equal(view["s"], trace.spikes("hid", 1, 2)[-1].astype(np.float32))


def test_bad_shapes_are_rejected(make_params):
    net = ReferenceNetwork(make_params())
    with pytest.raises(ValueError, match=r"\[T, 3\]"):
        net.run(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="armed"):
        net.run(np.zeros((4, 3)), np.zeros((4, 3)), np.ones(3, bool))
