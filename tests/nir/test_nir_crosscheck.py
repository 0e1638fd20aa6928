"""The exported P, I and D pathways of the authors' network run in Spyx and snnTorch on the real flight log03,
fed the reference's encoder spikes; every difference is reproduced by a named convention.

The consumers live in venvs of their own (scripts/nir_consumer_venv.sh); the test skips when one cannot
be built here."""

from __future__ import annotations

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.nir import diagnostics
from training.nir.crosscheck import consumer_python, format_report, run_crosscheck
from training.snn import iwta_ref
from training.snn.reference import ReferenceNetwork


def test_replay_with_our_rule_is_the_reference(tinysnn_params):
    rng = np.random.default_rng(0)
    setpoint = rng.normal(0, 60, (400, 3)).astype(np.float32)
    measured = rng.normal(0, 60, (400, 3)).astype(np.float32)
    trace = ReferenceNetwork(tinysnn_params).run(setpoint, measured, keep_spikes=True)
    for k, term in ((0, "p"), (2, "d")):
        pw = tinysnn_params.param_sets[0].pathway(term)
        current = iwta_ref.plain_current(trace.spikes("enc", 0, k), pw.w_in)
        replay = diagnostics.replay_lif(current, pw.decay_i, pw.decay_v, pw.theta0, "ours")
        assert np.array_equal(replay["spikes"], trace.spikes("hid", 0, k))
        zero = diagnostics.replay_lif(current, pw.decay_i, pw.decay_v, pw.theta0, "zero")
        assert not np.array_equal(zero["spikes"], replay["spikes"])


def consumers():
    found = {}
    for name in ("spyx", "snntorch"):
        try:
            found[name] = consumer_python(name)
        except UserFacingError as exc:
            pytest.skip(f"consumer {name} unavailable: {exc}")
    return found


@pytest.mark.slow
@pytest.mark.timeout(1200)  # may first build the two consumer venvs from PyPI
def test_crosscheck_on_log03(shared_data):
    check = run_crosscheck(
        f"tinysnn:{shared_data / 'tinysnn' / 'model_v2.pt'}",
        shared_data / "crazyflie-suite" / "pid_flown" / "log03",
        consumers=consumers(),
    )
    assert check.steps > 10_000
    report = format_report(check)
    by_consumer = {c.consumer.name: c for c in check.consumers}
    for c in check.consumers:
        assert c.round_trip_exact
        for p in c.pathways:
            assert p.decays_equal, (c.consumer.name, p.name)
            for run, stats in p.runs.items():
                # the consumer's own rule, replayed on our neurons, gives its spikes exactly
                assert stats["rule_replay_vs_consumer_spikes_differing"] == 0, (c.consumer.name, p.name, run)
    spyx = {p.name: p.runs["imported"] for p in by_consumer["spyx"].pathways}
    for name in ("roll_p", "roll_d"):  # plain LIF: identical spikes, terms equal to f32 rounding
        assert spyx[name]["hidden_spikes_differing"] == 0, report
        assert spyx[name]["reference"]["corr"] > 0.999999
        assert spyx[name]["reference"]["max_abs_diff"] < 0.05
    # I: Spyx runs CubaLIF without the threshold adaptation; it then equals our reference without IWTA
    assert spyx["roll_i"]["reference_without_iwta"]["max_abs_diff"] < 0.05
    assert spyx["roll_i"]["reference"]["corr"] < 0.5
    snn = {p.name: p.runs for p in by_consumer["snntorch"].pathways}
    assert snn["roll_d"]["subtract"]["reference"]["corr"] > 0.99
    assert snn["roll_p"]["imported"]["reference"]["corr"] < snn["roll_p"]["subtract"]["reference"]["corr"]
    assert check.costs["iwta_ignored"]["roll_p"]["max_abs_diff"] == 0.0
