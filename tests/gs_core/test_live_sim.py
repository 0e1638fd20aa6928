"""Flight tests over UDP against the simulator's server: a link that drops mid-flight fails the run; the stock
firmware then hovers on, the firmware patch's failsafe lands it."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from groundstation.crazyflie.link import connect
from groundstation.flight.fly import FlyOptions, fly_runs
from groundstation.flight.sequence import parse_sequence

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


def _fly_and_drop_the_link(sim, tmp_path, after_run, controller="pid"):
    """Fly SEQUENCE over udp:// against ``sim`` (stepped in real time), drop the link 3 s in, then call
    ``after_run(drop_time)`` (monotonic clock) while the simulator still runs. Returns the traces and
    notes of the flight."""
    from crazyflie_sim.crtp.udp_server import UdpCrtpServer
    from crazyflie_sim.sim_time import RealtimeRunner

    runner = RealtimeRunner(sim).start()
    while sim.time_s < 1.0:  # booted: before that the supervisor refuses the take-off (and the run fails)
        time.sleep(0.01)
    server = UdpCrtpServer(sim, port=_free_port()).start()
    dropped_at: list[float] = []

    def drop() -> None:
        dropped_at.append(time.monotonic())
        dropped_sim.append((sim.time_s, sim.patch.active_mask if sim.patch is not None else None))
        server.drop_link()

    dropped_sim: list[float] = []

    try:
        link = connect(server.uri, timeout_s=30.0, cache_dir=tmp_path)
        timer = threading.Timer(3.0, drop)
        timer.start()
        try:
            traces, notes = fly_runs(
                link, parse_sequence(SEQUENCE, "drop"), FlyOptions(controller, 1, tmp_path / "out")
            )
        finally:
            timer.cancel()
            link.close()
        assert dropped_at, "the flight ended before the link dropped"
        after_run(dropped_at[0], *dropped_sim[0])
    finally:
        server.stop()
        runner.stop()
    return traces, notes


def _assert_failed_and_kept(traces, notes, tmp_path) -> None:
    (trace,) = traces
    assert trace.failed
    assert "link lost" in trace.failure or "no telemetry" in trace.failure
    assert len(trace.time_s) > 100 and trace.time_s[-1] < 5.0
    assert (tmp_path / "out" / "run_001.csv").is_file()
    assert any("FAILED" in note for note in notes)


def test_link_drop_mid_flight_is_a_failed_run_that_is_kept_and_stock_firmware_hovers_on(tmp_path):
    """Stock firmware (no patch): nothing can land it once the link is gone; it hovers at its last goal."""
    from crazyflie_sim.firmware import crazyflie

    sim = crazyflie.SimCrazyflie(seed=3)

    def still_hovering(dropped_at: float, _dropped_sim: float, _mask) -> None:
        # by then the patched firmware has landed (1.5 s + about 1.4 s of landing; see the test below)
        time.sleep(max(0.0, dropped_at + 4.0 - time.monotonic()))
        assert sim.true_state().position[2] > 0.4 and all(sim.motor_commands)

    traces, notes = _fly_and_drop_the_link(sim, tmp_path, still_hovering)
    _assert_failed_and_kept(traces, notes, tmp_path)


@pytest.mark.parametrize("controller", ["pid", "snn"])
def test_link_drop_mid_flight_with_the_patch_lands_and_stops_the_motors(tmp_path, controller, deck_host):
    """The firmware patch's failsafe (cf_firmware_patch/src/snn_failsafe.h), armed by ``fly`` for both
    controllers: no packet from the ground for 1 s (crtpIsConnected) + snn_safe.landMs (500 ms) lands
    over max(z / 0.4 m/s, 1 s); nominally on the ground, motors off, 2.9 s of simulated time after the
    drop. With the SNN, the deck (deck_sim in real time) flies roll and pitch until then."""
    from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights
    from crazyflie_sim.firmware import crazyflie
    from crazyflie_sim.firmware.sim_config import SimConfig
    from crazyflie_sim.patch_c.failsafe import SafeState

    sim = crazyflie.SimCrazyflie(SimConfig(teensy_deck=True), seed=3)
    deck = DeckInTheLoop.start(sim, "realtime", default_weights()) if controller == "snn" else None
    landed: dict[str, float] = {}
    drove: list[int] = []

    def lands(dropped_at: float, dropped_sim: float, mask_at_drop: int) -> None:
        drove.append(mask_at_drop)
        deadline = dropped_at + 12.0  # a hang guard; the figures below are simulated time
        while time.monotonic() < deadline:
            with sim.lock:
                stopped = not any(sim.motor_commands) and sim.true_state().on_ground
                state = sim.patch.safe.state
                now = sim.time_s
            if stopped and state in (SafeState.LANDING, SafeState.LANDED_AFTER_LOSS):
                landed["after_s"] = now - dropped_sim
                return
            time.sleep(0.05)

    try:
        traces, notes = _fly_and_drop_the_link(sim, tmp_path, lands, controller)
    finally:
        if deck is not None:
            deck.close()
    _assert_failed_and_kept(traces, notes, tmp_path)
    assert "after_s" in landed, "the patched Crazyflie did not land within 12 s of the link drop"
    assert 1.5 < landed["after_s"] < 4.5  # not before the failsafe's delay; landed over about 1.4 s
    assert sim.patch.safe.landings == 1
    if controller == "snn":
        assert drove == [0b011]  # the SNN flew roll and pitch when the link dropped
    print(f"{controller}: on the ground, motors off, {landed['after_s']:.2f} s (sim) after the link drop")
