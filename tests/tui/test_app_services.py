"""The UI-free services under groundstation/app_services: ring buffers, URI history, status rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundstation.app_services import uri_history
from groundstation.app_services.live import (
    LinkStatus,
    controller_label,
    dashboard_spec,
    flight_state,
    fold_link_event,
)
from groundstation.app_services.ring import RingBuffer
from groundstation.app_services.training_runs import flight_paths
from groundstation.crazyflie.events import Battery, LinkEvent, LinkQuality


def test_ring_buffer_keeps_the_last_rows_in_order():
    ring = RingBuffer(("t", "v"), capacity=4)
    assert ring.latest()["t"].size == 0
    for k in range(6):
        ring.append({"t": float(k), "v": 10.0 * k})
    kept = ring.latest()
    assert kept["t"].tolist() == [2.0, 3.0, 4.0, 5.0]
    assert kept["v"].tolist() == [20.0, 30.0, 40.0, 50.0]
    assert ring.total == 6
    kept["t"][0] = -1  # a copy: the reader cannot change the buffer
    assert ring.latest()["t"][0] == 2.0
    ring.append({"t": 6.0})  # a channel not in the row is NaN
    assert math.isnan(ring.latest()["v"][-1])
    with pytest.raises(ValueError):
        RingBuffer(("t",), capacity=0)


def test_uri_history_round_trip_and_bad_files(tmp_path):
    path = tmp_path / "h.json"
    assert uri_history.load_history(path) == ([], "")
    history = uri_history.remember(uri_history.remember([], "radio://0/80/2M"), "sim://0")
    assert history == ["sim://0", "radio://0/80/2M"]
    assert uri_history.remember(history, "radio://0/80/2M") == ["radio://0/80/2M", "sim://0"]
    assert uri_history.save_history(path, history) == ""
    assert uri_history.load_history(path) == (history, "")
    path.write_text('{"not": "a list"}')
    loaded, note = uri_history.load_history(path)
    assert loaded == [] and "not a JSON list" in note
    assert path.read_text() == '{"not": "a list"}'  # kept as it was, not overwritten
    path.write_text("{broken")
    assert "not readable" in uri_history.load_history(path)[1]
    assert len(uri_history.remember([f"udp://h:{i}" for i in range(40)], "sim://0")) == uri_history.LIMIT


def test_default_uri_prefers_hardware_then_history_then_the_simulator():
    assert uri_history.default_uri(["sim://0", "radio://0/80/2M"], ["usb://0"]) == "radio://0/80/2M"
    assert uri_history.default_uri(["sim://0"], ["usb://0"]) == "usb://0"
    assert uri_history.default_uri([], []) == "sim://0"


def test_flight_state_and_controller_rules():
    assert flight_state({}) == "unknown"
    assert flight_state({"sys.isFlying": 0.0, "sys.armed": 0.0}) == "on ground"
    assert flight_state({"sys.isFlying": 0.0, "sys.armed": 1.0}) == "armed"
    assert flight_state({"sys.isFlying": 1.0, "sys.armed": 1.0}) == "flying"
    assert flight_state({"sys.isFlying": 1.0, "sys.isTumbled": 1.0}) == "tumbled"
    assert controller_label({}, has_snn_link=False) == "PID (stock firmware)"
    assert controller_label({"snn_link.active": 0.0}, has_snn_link=True) == "PID"
    assert controller_label({"snn_link.active": 3.0}, has_snn_link=True) == "SNN (roll, pitch)"
    assert controller_label({"snn_link.active": np.nan}, has_snn_link=True) == "PID"


def test_link_events_fold_into_the_status():
    status = LinkStatus(uri="radio://0/80/2M")
    status = fold_link_event(status, LinkEvent("connected", "radio://0/80/2M"))
    status = fold_link_event(status, LinkQuality("radio://0/80/2M", percent=87.0))
    status = fold_link_event(status, LinkQuality("radio://0/80/2M", latency_ms=4.5))
    status = fold_link_event(status, Battery("radio://0/80/2M", 3.9))
    assert (status.state, status.link_quality_percent, status.latency_ms, status.battery_v) == (
        "connected",
        87.0,
        4.5,
        3.9,
    )
    assert (
        fold_link_event(status, LinkEvent("lost", "radio://0/80/2M", "Too many packets lost")).state == "lost"
    )


def test_dashboard_spec_needs_only_the_gyro():
    spec = dashboard_spec()
    required = [v.name for v in spec.variables if not v.optional]
    assert required == ["gyro.x", "gyro.y", "gyro.z"]
    assert spec.period_ms % 10 == 0


def test_flight_paths_expand_folders_of_flights(tmp_path):
    (tmp_path / "flights" / "a").mkdir(parents=True)
    (tmp_path / "flights" / "b").mkdir()
    (tmp_path / "one").mkdir()
    (tmp_path / "one" / "manifest.json").write_text("{}")
    assert flight_paths([str(tmp_path / "flights"), str(tmp_path / "one")]) == [
        tmp_path / "flights" / "a",
        tmp_path / "flights" / "b",
        tmp_path / "one",
    ]
