"""Flight tests over UDP against the simulator's server: a link that drops mid-flight fails the run."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from groundstation.flight.live import FlyOptions, fly_runs
from groundstation.flight.sequence import parse_sequence
from groundstation.link import connect

SEQUENCE = {
    "name": "drop-test",
    "steps": [
        {"takeoff": {"height": 0.5, "duration": 1.0}},
        {"hold": 1.0},
        {"go_to": {"x": 0.3, "y": 0.0, "z": 0.5, "duration": 1.0}},
        {"hold": 3.0},
        {"land": {"duration": 1.0}},
    ],
}


def _free_port() -> int:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    return port


def test_link_drop_mid_flight_is_a_failed_run_that_is_kept(tmp_path):
    crazyflie = pytest.importorskip("groundstation.sim.firmware.crazyflie")
    from groundstation.sim.crtp.udp_server import UdpCrtpServer
    from groundstation.sim.runner import RealtimeRunner

    sim = crazyflie.SimCrazyflie(seed=3)
    runner = RealtimeRunner(sim).start()
    while sim.time_s < 1.0:  # booted: before that the supervisor refuses the take-off (and the run fails)
        time.sleep(0.01)
    server = UdpCrtpServer(sim, port=_free_port()).start()
    try:
        link = connect(server.uri, timeout_s=30.0, cache_dir=tmp_path)
        timer = threading.Timer(3.0, server.drop_link)
        timer.start()
        try:
            traces, notes = fly_runs(
                link, parse_sequence(SEQUENCE, "drop"), FlyOptions("pid", 1, tmp_path / "out")
            )
        finally:
            timer.cancel()
            link.close()
    finally:
        server.stop()
        runner.stop()
    (trace,) = traces
    assert trace.failed
    assert "link lost" in trace.failure or "no telemetry" in trace.failure
    assert len(trace.time_s) > 100 and trace.time_s[-1] < 5.0
    assert (tmp_path / "out" / "run_001.csv").is_file()
    assert any("FAILED" in note for note in notes)
