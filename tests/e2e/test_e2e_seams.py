"""The seams the end-to-end loop needed, each on its own and fast: a stream recording (no PID terms, an
``armed`` flag) is trainable, a take-off the Crazyflie does not follow fails the run, and ``--port sim://N``
names a simulated deck or says why there is none."""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.deck.ports import choose_deck_port
from groundstation.flight.runner import FlightRunner
from groundstation.flight.sequence import parse_sequence
from groundstation.telemetry.session import MergedSample
from neurocf_common.errors import UserFacingError
from training.data.dataset import dataset_in_memory
from training.data.flight import flight_from_dataset, pid_channels
from training.data.segments import flight_window, thrust_off
from training.data.synthetic import GROUND_S, synthetic_columns
from training.windows import flight_series, recomputed_pid_terms

RATE_HZ = 500.0


def _stream_like(seed: int = 3, duration_s: float = 12.0, gap_at: int | None = None):
    """A synthetic flight as the app-channel stream records it: setpoints, gyro and armed, no terms.
    Returns the flight and the PID terms the synthetic generator computed for it."""
    columns = synthetic_columns(seed, duration_s, "mixed")
    terms = np.stack(
        [np.stack([columns.pop(name) for name in pid_channels(t)], axis=1) for t in "PID"], axis=-1
    )
    n = len(columns["timestamp_us"])
    columns["armed"] = (np.arange(n) >= int(GROUND_S * RATE_HZ)).astype(np.uint8)
    if gap_at is not None:  # samples lost: the stamps jump by 10 periods
        columns["timestamp_us"] = columns["timestamp_us"] + np.where(np.arange(n) >= gap_at, 20_000, 0)
    channels = [{"name": "timestamp_us", "dtype": "int64", "unit": "us"}]
    channels += [
        {"name": k, "dtype": "uint8" if k == "armed" else "float32", "unit": ""}
        for k in columns
        if k != "timestamp_us"
    ]
    fields = {
        "name": "stream-like",
        "source_kind": "appchannel",
        "channels": channels,
        "rate_hz": RATE_HZ,
        "synchronous": True,
    }
    return flight_from_dataset(dataset_in_memory(fields, columns, "stream-like")), terms


def test_the_armed_flag_tells_ground_from_flight():
    flight, _ = _stream_like()
    off = thrust_off(flight)
    assert off[: int(GROUND_S * RATE_HZ)].all() and not off[int(GROUND_S * RATE_HZ) :].any()
    assert flight_window(flight).run_start == int(GROUND_S * RATE_HZ)


def test_stream_flights_get_the_reference_pid_terms_recomputed_exactly():
    flight, logged = _stream_like()
    assert not flight.has_pid()
    window = flight_window(flight)
    recomputed = recomputed_pid_terms(flight, window)
    assert np.array_equal(recomputed.astype(np.float32), logged.astype(np.float32))
    series = flight_series(flight, (0, 1), window)
    assert np.array_equal(series.target, logged[:, :2].astype(np.float32))


def test_a_stream_flight_with_a_gap_is_refused_with_the_reason():
    flight, _ = _stream_like(gap_at=2500)
    with pytest.raises(UserFacingError, match="samples are missing before sample 2500"):
        recomputed_pid_terms(flight, flight_window(flight))


class _Grounded:
    """A Crazyflie that ignores every command: telemetry flows, z stays 0 (a refused take-off)."""

    def __init__(self) -> None:
        self.t, self.calls = 0.0, []

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(seconds, 1e-3)

    def poll(self):
        values = {f"stateEstimate.{a}": 0.0 for a in "xyz"} | {
            "stabilizer.roll": 0.0,
            "stabilizer.pitch": 0.0,
        }
        return [MergedSample(int(self.t * 1000), values, {})], []

    def takeoff(self, *args) -> None:
        self.calls.append("takeoff")

    def go_to(self, *args) -> None:
        self.calls.append("go_to")

    def land(self, *args) -> None:
        self.calls.append("land")

    def stop(self) -> None:
        self.calls.append("stop")


def test_a_take_off_that_does_not_lift_fails_the_run_before_the_step():
    sequence = parse_sequence(
        {
            "name": "t",
            "steps": [
                {"takeoff": {"height": 1.0, "duration": 2.0}},
                {"hold": 1.0},
                {"go_to": {"x": 0.5, "y": 0.0, "z": 1.0, "duration": 2.0}},
                {"land": {"duration": 2.0}},
            ],
        },
        "t",
    )
    crazyflie = _Grounded()
    trace = FlightRunner(sequence, crazyflie, crazyflie, crazyflie).fly("pid")
    assert trace.failed and "did not take off" in trace.failure
    assert "go_to" not in crazyflie.calls and crazyflie.calls[-1] == "stop"


def test_deck_port_sim_uri_without_a_deck_says_so():
    from crazyflie_sim.firmware.crazyflie import SimCrazyflie
    from crazyflie_sim.registration import register, unregister

    unregister()
    simulator = register()  # the stock firmware, as `groundstation COMMAND` without --sim-deck
    try:
        simulator.fleet.attach(0, SimCrazyflie(seed=0))
        with pytest.raises(UserFacingError, match="carries no simulated deck: run the command with"):
            choose_deck_port("sim://0", simulator=simulator)
        with pytest.raises(UserFacingError, match="malformed"):
            choose_deck_port("sim://zero", simulator=simulator)
        with pytest.raises(UserFacingError, match="no simulator is registered in this process"):
            choose_deck_port("sim://0")
    finally:
        unregister()
