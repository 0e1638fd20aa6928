"""Each mechanism of docs/network.md against hand-computed values and expected statistics."""

from __future__ import annotations

import numpy as np

from training.snn import encoder_ref, iwta_ref, lif_ref, readout_ref
from training.snn.params import InputKind, NetworkParams, ParamSet, PathwayParams, RngKind
from training.snn.reference import ReferenceNetwork
from training.snn.rng import ctrhash_uniforms

F32 = np.float32


def pathway(n: int, **overrides) -> PathwayParams:
    fields = dict(
        input_scale=1.0,
        tau=0.5,
        gain=1.0,
        out_scale=1.0,
        enc_offset=np.full(n, 0.5),
        enc_slope=np.where(np.arange(n) % 2 == 0, 0.5, -0.5),
        w_in=np.ones(n),
        decay_i=np.zeros(n),
        decay_v=np.zeros(n),
        theta0=np.ones(n),
        thresh_add=np.zeros(n),
        counter_bound=np.zeros(n),
        w_out=np.zeros(n),
    )
    fields.update(overrides)
    return PathwayParams(**fields)


def roll_only(p=None, i=None, d=None, seed: int = 5) -> NetworkParams:
    return NetworkParams(
        param_sets=(ParamSet(p or pathway(2), i or pathway(2), d or pathway(2)),),
        axis_param_set=(0, 0, 0),
        axis_mask=0b001,
        input_kind=(InputKind.ERROR, InputKind.ERROR, InputKind.MEASUREMENT),
        rng_kind=RngKind.CTRHASH32,
        rng_seed=seed,
    )


def roll_inputs(values, setpoint=None):
    n = len(values)
    measured = np.zeros((n, 3), dtype=F32)
    measured[:, 0] = values
    target = np.zeros((n, 3), dtype=F32)
    if setpoint is not None:
        target[:, 0] = setpoint
    return target, measured


# ---------------------------------------------------------------------------------------------- encoder


def test_input_scaling_is_one_f64_product_rounded_once():
    u = np.array([0.1, -3.3, 123.456], dtype=F32)
    expected = [np.float32(float(v) * -0.005) for v in u]
    assert encoder_ref.scale_input(u, -0.005).tolist() == expected
    # the error is f32(r - m): with r = 1e8 and m = 1, f32 cannot hold the difference exactly
    assert encoder_ref.pathway_input(np.float32(1e8), np.float32(1), InputKind.ERROR) == np.float32(1e8)
    assert encoder_ref.pathway_input(np.float32(7), np.float32(2), InputKind.MEASUREMENT) == np.float32(2)


def test_encoder_rate_is_the_clipped_tuning_curve():
    slopes = np.array([0.7, -0.7, 0.3, -0.3, 2.0, -2.0], dtype=F32)
    offsets = np.full(6, 0.5, dtype=F32)
    uniforms = ctrhash_uniforms(11, np.arange(20000, dtype=np.uint64), 6)
    for x in (-0.6, -0.2, 0.0, 0.25, 0.6):
        spikes = encoder_ref.encode(np.float32(x), slopes, offsets, uniforms)
        rate = spikes.mean(axis=0)
        expected = np.clip(slopes.astype(float) * x + 0.5, 0, 1)
        assert np.all(np.abs(rate - expected) < 0.015), (x, rate, expected)


def test_encoder_spike_is_strict_and_tuning_has_two_roundings():
    slope, offset = np.array([0.7], dtype=F32), np.array([0.5], dtype=F32)
    tuned = encoder_ref.tuning(np.float32(0.1), slope, offset)
    assert tuned[0] == np.float32(np.float32(np.float32(0.7) * np.float32(0.1)) + np.float32(0.5))
    assert not encoder_ref.encode(np.float32(0.1), slope, offset, tuned)[0]  # tuned == U: no spike
    assert encoder_ref.encode(np.float32(0.1), slope, offset, np.nextafter(tuned, F32(0)))[0]


# -------------------------------------------------------------------------------------------------- LIF


def test_lif_hand_trace_with_soft_reset():
    # δi = δv = 0.5, I = 1 every step, θ = 1 (all values dyadic, so exact):
    #   step 1: c = 1,    v = 0 + 1      = 1    -> spike, v = 0
    #   step 2: c = 1.5,  v = 0 + 1.5    = 1.5  -> spike, v = 0.5
    #   step 3: c = 1.75, v = 0.25+1.75  = 2.0  -> spike, v = 1.0
    #   step 4 (I = 0): c = 0.875, v = 0.5 + 0.875 = 1.375 -> spike, v = 0.375
    #   step 5 (I = 0): c = 0.4375, v = 0.1875 + 0.4375 = 0.625 -> no spike
    half, one = np.array([0.5], F32), np.array([1.0], F32)
    c = v = np.zeros(1, F32)
    trace = []
    for current in (1, 1, 1, 0, 0):
        c, v, s = lif_ref.lif_step(c, v, np.array([current], F32), half, half, one)
        trace.append((float(c[0]), float(v[0]), bool(s[0])))
    assert trace == [
        (1.0, 0.0, True),
        (1.5, 0.5, True),
        (1.75, 1.0, True),
        (0.875, 0.375, True),
        (0.4375, 0.625, False),
    ]


def test_lif_threshold_is_non_strict():
    c, v, s = lif_ref.lif_step(
        np.zeros(2, F32),
        np.zeros(2, F32),
        np.array([0.75, 0.75], F32),
        np.zeros(2, F32),
        np.zeros(2, F32),
        np.array([0.75, 0.7500001], F32),
    )
    assert s.tolist() == [True, False] and v.tolist() == [0.0, np.float32(0.75)]


# ------------------------------------------------------------------------------------------------- IWTA


def test_iwta_counters_drift_with_the_pair_difference_and_clamp():
    # unit 0 always fires, its partner never: t0 falls by 1 per step, t1 rises; bound B = 4 (k = 0.25)
    enc = np.array([True, False])
    partner = enc[iwta_ref.partner_index(2)]
    bound = np.full(2, 4.0, F32)
    counter = np.zeros(2, F32)
    history = []
    for _ in range(6):
        counter = iwta_ref.counter_step(counter, enc, partner, bound)
        history.append(counter.tolist())
    assert history == [[-1, 1], [-2, 2], [-3, 3], [-4, 4], [-4, 4], [-4, 4]]
    theta = iwta_ref.threshold(np.ones(2, F32), np.full(2, 0.25, F32), counter)
    assert theta.tolist() == [0.0, 2.0]
    # both members of a pair drive both neurons, each through its own weight
    w = np.array([0.3, 0.3], F32)
    assert iwta_ref.iwta_current(enc, partner, w).tolist() == [np.float32(0.3), np.float32(0.3)]
    assert iwta_ref.iwta_current(np.array([True, True]), np.array([True, True]), w)[0] == np.float32(0.6)


def test_iwta_clamp_after_a_non_integer_bound():
    bound = np.array([np.float32(1.0) / np.float32(0.0012)] * 2, F32)  # 833.333313
    counter = np.array([-bound[0], bound[0]], F32)
    moved = iwta_ref.counter_step(counter, np.array([False, True]), np.array([True, False]), bound)
    assert moved.tolist() == [np.float32(-bound[0] + 1), np.float32(bound[0] - 1)]


def test_saturating_input_drives_thresholds_to_the_bounds():
    n = 8
    k = np.full(n, 0.05, F32)
    i = pathway(n, thresh_add=k, counter_bound=(F32(1) / k).astype(F32), decay_v=np.full(n, 0.9))
    params = roll_only(i=i)  # iwta_mask defaults to 0b010: I adapts
    setpoint, measured = roll_inputs(np.zeros(60), setpoint=np.full(60, 5.0))  # x = 5: odd units silent
    trace = ReferenceNetwork(params).run(setpoint, measured)
    state = trace.final_state.pathway(trace.layout, 0, 1)
    assert state["t"].tolist() == [-20.0, 20.0] * 4  # even units fire alone: their counters hit -B
    assert np.all(state["theta"] >= 0) and np.all(state["theta"] <= 2)
    assert state["theta"].tolist() == [0.0, 2.0] * 4


# ---------------------------------------------------------------------------------------------- readout


def test_readout_sum_is_sequential_f32():
    w = np.array([1e8, 1.0, -1e8, 1.0], F32)
    spikes = np.ones((1, 4), bool)
    # sequential: ((1e8 + 1) + -1e8) + 1 = (1e8 + -1e8) + 1 = 1 ; the exact sum would be 2
    assert readout_ref.readout_sum(w, spikes)[0] == np.float32(1.0)
    # an all-silent layer with negative weights sums to +0 (acc starts at +0), not -0
    silent = readout_ref.readout_sum(np.array([-1.0, -2.0], F32), np.zeros((1, 2), bool))[0]
    assert silent == 0 and not np.signbit(silent)


def test_leaky_readout_and_output_scale():
    tau = np.float32(0.75)
    y = readout_ref.leaky_step(np.float32(2.0), np.float32(4.0), tau)
    assert y == np.float32(2.0 * 0.75 + 4.0 * 0.25)
    assert readout_ref.output_term(np.float32(2.5), np.float32(2.0), np.float32(-10.0)) == np.float32(-50.0)


# ------------------------------------------------------------------------------------------- derivative


def derivative_network() -> NetworkParams:
    """D with 20 fast and 20 slow pairs on perfect integrators (δv = 1), so both groups have DC gain 1:
    fast: δi = 0, w = 1 (spike = encoder spike); slow: δi = 0.98, w = 0.02 (a 49-step low-pass of it).
    Slow output weights have the opposite sign, so the readout is x(t) − x(t − lag): the slope."""
    n, fast = 80, np.arange(80) < 40
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    d = pathway(
        n,
        decay_i=np.where(fast, 0.0, 0.98),
        decay_v=np.ones(n),
        w_in=np.where(fast, 1.0, 0.02),
        w_out=np.where(fast, sign, -sign),
        tau=0.95,
    )
    return roll_only(d=d)


def test_derivative_pair_responds_to_the_slope_of_a_ramp():
    net = ReferenceNetwork(derivative_network())
    ramp = np.linspace(-0.5, 0.5, 2000)
    means = {}
    for name, values in (("up", ramp), ("down", -ramp), ("flat", np.full(2000, 0.2))):
        li = net.run(*roll_inputs(values)).li[:, 0, 2]
        means[name] = float(li[300:].mean())
    assert means["up"] > 0.3 and means["down"] < -0.3, means
    assert abs(means["flat"]) < 0.15, means


def test_derivative_pair_follows_the_derivative_of_a_sine():
    net = ReferenceNetwork(derivative_network())
    steps = np.arange(2000)
    values = 0.4 * np.sin(2 * np.pi * steps / 1000)
    li = net.run(*roll_inputs(values)).li[300:, 0, 2]
    with_slope = np.corrcoef(li, np.cos(2 * np.pi * steps[300:] / 1000))[0, 1]
    with_value = np.corrcoef(li, values[300:])[0, 1]
    assert with_slope > 0.7 and with_slope > with_value + 0.4, (with_slope, with_value)
