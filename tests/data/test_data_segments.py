"""Lift-off, gaps, the scoring window, and the agreement of the reference PID with the real logs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from training.data.agreement import flight_agreement, integral_from_logged_i
from training.data.flight import load_flight
from training.data.segments import flight_window, gap_starts, lift_off_index, segments, thrust_off
from training.data.synthetic import synthetic_flight

# (log, lift-off index, score start, score stop) measured on the authors' logs
REAL_WINDOWS = [
    ("pid_flown/log00", 3050, 4064, 12972),
    ("pid_flown/log03", 3092, 4106, 12901),
    ("pid_flown/log06", 2561, 3575, 12681),
    ("snn_flown/log04", 3062, 4076, 11614),
    ("snn_flown/log07", 3262, 4276, 13532),
]


@pytest.mark.shared_data
@pytest.mark.parametrize(("name", "lift_off", "start", "stop"), REAL_WINDOWS)
def test_real_windows(shared_data, name, lift_off, start, stop):
    flight = load_flight(shared_data / "crazyflie-suite" / name)
    window = flight_window(flight)
    assert (window.run_start, window.score_start, window.score_stop) == (lift_off, start, stop)
    assert window.skipped_reason is None
    assert flight.t_s[start] - flight.t_s[lift_off] == pytest.approx(2.0, abs=0.005)
    # the deck's SNN starts within a few ticks of the PID's thrust-on (it is reset while thrust is 0)
    first_snn = int(np.flatnonzero(np.any(flight.snn_p[:, :2] != 0, axis=1))[0])
    assert 0 <= first_snn - lift_off <= 4


@pytest.mark.shared_data
def test_short_and_crashing_flights_are_skipped_with_a_warning(shared_data):
    for name in ("snn_flown/log02", "snn_flown/log00"):
        flight = load_flight(shared_data / "crazyflie-suite" / name)
        with pytest.warns(UserWarning, match="skipped"):
            window = flight_window(flight)
        assert window.skipped_reason and "< 5 s" in window.skipped_reason
        assert window.stop_cause == "|gyro| > 150 deg/s"


@pytest.mark.shared_data
def test_ground_ticks_show_the_reset(shared_data):
    flight = load_flight(shared_data / "crazyflie-suite/pid_flown/log03")
    off = thrust_off(flight)
    assert off[:3091].all() and not off[3092:].any()
    # entering a tick from reset: I is one step from zero, tiny next to the flying integral
    assert np.abs(flight.pid_i[:3000, 0]).max() < 5 < np.abs(flight.pid_i[4000:, 0]).max()


@pytest.mark.shared_data
def test_gaps_split_segments_and_are_never_bridged(shared_data):
    flight = load_flight(shared_data / "crazyflie-suite/pid_flown/log03")
    starts = gap_starts(flight).tolist()
    assert starts == [19, 33, 38, 62, 64, 173, 4881]
    pieces = segments(flight)
    assert [p.start for p in pieces] == [0, *starts] and sum(len(p) for p in pieces) == flight.n_samples
    assert 4888 in gap_starts(flight, periods=1.75).tolist()  # a single dropped tick (4.0 ms spacing)


def test_synthetic_flight_window():
    flight = synthetic_flight(4, 12.0)
    assert lift_off_index(flight) == 500  # 1 s on the ground at 500 Hz
    window = flight_window(flight)
    assert (window.score_start, window.score_stop, window.stop_cause) == (1500, 6000, "end of log")


def test_too_short_synthetic_flight_is_skipped():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        window = flight_window(synthetic_flight(4, 7.0))
    assert window.skipped_reason is not None and any("skipped" in str(w.message) for w in caught)


@pytest.mark.shared_data
def test_reference_pid_reproduces_the_logged_terms(shared_data):
    flight = load_flight(shared_data / "crazyflie-suite/pid_flown/log03")
    rows = {(r.axis, r.term): r for r in flight_agreement(flight)}
    for axis in ("roll", "pitch", "yaw"):
        assert rows[(axis, "P")].frac_exact == 1.0 and rows[(axis, "P")].n == flight.n_samples
        assert rows[(axis, "I")].frac_exact == 1.0  # FMA-exact integral, resets and re-syncs restored
        assert rows[(axis, "D")].frac_exact == 1.0
    assert rows[("roll", "I")].n == flight.n_samples - 2  # the two ticks after dropped samples
    naive = {(r.axis, r.term): r for r in flight_agreement(flight, resync=False)}
    assert naive[("roll", "P")].frac_exact == 1.0
    assert naive[("roll", "I")].frac_exact < 0.01 and naive[("roll", "D")].frac_exact < 0.8


@pytest.mark.shared_data
def test_crash_log_agrees_through_the_crash(shared_data):
    flight = load_flight(shared_data / "crazyflie-suite/pid_flown/log00")
    rows = {(r.axis, r.term): r for r in flight_agreement(flight)}
    assert np.abs(flight.pid_d).max() > 3e5  # the crash transient
    assert all(r.frac_exact == 1.0 for r in rows.values())


def test_integral_inversion():
    for logged in (1174.8085, -3.25, 16650.0, 0.0):
        x = integral_from_logged_i(logged, 500.0)
        assert np.float32(np.float32(500.0) * np.float32(x)) == np.float32(logged)


def _bare_flight(extra: dict[str, np.ndarray], n: int = 3000):
    from training.data.dataset import dataset_in_memory
    from training.data.flight import flight_from_dataset

    columns = {"timestamp_us": np.arange(n, dtype=np.int64) * 2000}
    for name in (
        "gyro.x",
        "gyro.y",
        "gyro.z",
        "controller.rollRate",
        "controller.pitchRate",
        "controller.yawRate",
    ):
        columns[name] = np.zeros(n, np.float32)
    columns.update(extra)
    channels = [("timestamp_us", "int64")] + [(k, "float32") for k in columns if k != "timestamp_us"]
    fields = {"source_kind": "appchannel", "channels": channels, "rate_hz": 500.0, "synchronous": True}
    return flight_from_dataset(dataset_in_memory(fields, columns, "bare"))


def test_a_logged_thrust_channel_decides_ground():
    thrust = np.zeros(3000, np.float32)
    thrust[700:] = 30000.0
    flight = _bare_flight({"controller.cmd_thrust": thrust})
    assert lift_off_index(flight) == 700


def test_no_ground_witness_is_a_clear_error():
    from neurocf_common.errors import UserFacingError

    with pytest.raises(UserFacingError, match="cannot tell ground from flight"):
        flight_window(_bare_flight({}))
