"""The real cflib 0.1.34 against the simulated link, sim:// and udp://, with a stand-in Crazyflie."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from sim_link_stand_in import StandInCrazyflie, wait_for

from crazyflie_sim.crtp.link_faults import DOWN, UP, LinkFaults
from crazyflie_sim.crtp.packets import Port
from crazyflie_sim.crtp.udp_server import BASE_PORT, UdpCrtpServer


def free_scan_port() -> int:
    """A free port among the ten cflib scans (other tests or a running simulator may hold some)."""
    for port in range(BASE_PORT, BASE_PORT + 10):
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.bind(("127.0.0.1", port))
            return port
        except OSError:
            continue
        finally:
            probe.close()
    pytest.skip("all ten cflib scan ports are in use")


def open_sync(uri: str, cache: Path | None = None) -> tuple[SyncCrazyflie, float]:
    scf = SyncCrazyflie(uri, cf=Crazyflie(rw_cache=str(cache) if cache else None))
    start = time.monotonic()
    scf.open_link()
    return scf, time.monotonic() - start


def log_for(scf: SyncCrazyflie, seconds: float, period_ms: int = 10) -> list[int]:
    """Timestamps of every log callback of a two-variable block over `seconds`."""
    stamps: list[int] = []
    config = LogConfig("link-test", period_ms)
    config.add_variable("gyro.x")
    config.add_variable("stabilizer.thrust")
    config.data_received_cb.add_callback(lambda ts, data, conf: stamps.append(ts))
    scf.cf.log.add_config(config)
    config.start()
    time.sleep(seconds)
    config.stop()
    time.sleep(0.05)
    return stamps


def test_sim_uri_connects_fast_and_writes_params_with_echo(sim_fleet):
    scf, connect_s = open_sync("sim://0")
    try:
        print(f"sim:// connect {connect_s * 1000:.1f} ms")
        assert connect_s < 1.0
        scf.wait_for_params()
        assert float(scf.cf.param.get_value("pid_rate.roll_kp")) == 250.0
        echoed = threading.Event()
        seen = []

        def on_update(name, value):
            seen.append((name, value))
            echoed.set()

        scf.cf.param.add_update_callback(group="pid_rate", name="roll_kp", cb=on_update)
        scf.cf.param.set_value("pid_rate.roll_kp", 123.5)
        assert echoed.wait(1.0), "cflib saw no write echo"
        assert seen[-1] == ("pid_rate.roll_kp", "123.5")
        assert sim_fleet.sim(0).values["kp"] == 123.5
        with pytest.raises(AttributeError, match="read-only"):
            scf.cf.param.set_value("test.ro", 4)
    finally:
        scf.close_link()


def test_persistent_params_through_cflib(sim_fleet):
    with SyncCrazyflie("sim://0", cf=Crazyflie()) as scf:
        scf.wait_for_params()
        assert scf.cf.param.toc.get_element_by_complete_name("test.nvm").is_persistent()
        assert not scf.cf.param.toc.get_element_by_complete_name("pid_rate.roll_kp").is_persistent()
        results: dict[str, object] = {}
        done = threading.Event()

        def keep(key):
            def callback(name, value):
                results[key] = value
                done.set()

            return callback

        for key, call in (
            ("store", lambda cb: scf.cf.param.persistent_store("test.nvm", cb)),
            ("state", lambda cb: scf.cf.param.persistent_get_state("test.nvm", cb)),
            ("default", lambda cb: scf.cf.param.get_default_value("test.nvm", cb)),
            ("clear", lambda cb: scf.cf.param.persistent_clear("test.nvm", cb)),
        ):
            done.clear()
            call(keep(key))
            assert done.wait(1.0), f"no answer to {key}"
        assert results["store"] is True and results["clear"] is True
        assert results["state"].is_stored and results["state"].stored_value == 1.5
        assert results["default"] == 1.5


def test_toc_cache_hit_skips_the_download_and_misses_when_the_toc_changes(sim_fleet, tmp_path):
    responder = sim_fleet.link(0).responder
    item_requests = []
    original = responder.handle

    def counting(packet):
        if packet.port in (Port.LOG, Port.PARAM) and packet.channel == 0 and packet.data[:1] == b"\x02":
            item_requests.append(packet.port)
        return original(packet)

    responder.handle = counting
    # Close only once the parameter values are in: cflib 0.1.34 can deadlock its send lock when a
    # link closes while its parameter updater is still sending.
    with SyncCrazyflie("sim://0", cf=Crazyflie(rw_cache=str(tmp_path))) as scf:
        scf.wait_for_params()
    files = {p.name for p in tmp_path.glob("*.json")}
    assert files == {f"{responder.log.toc.crc:08X}.json", f"{responder.param.toc.crc:08X}.json"}
    first_download = len(item_requests)
    assert first_download == len(responder.log.toc) + len(responder.param.toc)

    with SyncCrazyflie("sim://0", cf=Crazyflie(rw_cache=str(tmp_path))) as scf:
        assert len(item_requests) == first_download, "a cached TOC was downloaded again"
        assert scf.cf.log.toc.get_element_by_complete_name("gyro.x") is not None
        scf.wait_for_params()

    old_crc = responder.log.toc.crc
    sim_fleet.sim(0).variables.add_log("extra", "new", "float", lambda: 0.0)
    with SyncCrazyflie("sim://0", cf=Crazyflie(rw_cache=str(tmp_path))) as scf:
        assert responder.log.toc.crc != old_crc
        assert scf.cf.log.toc.get_element_by_complete_name("extra.new") is not None
        scf.wait_for_params()
    assert len(list(tmp_path.glob("*.json"))) == 3


def test_log_at_100_hz_without_drops(sim_fleet):
    with SyncCrazyflie("sim://0", cf=Crazyflie()) as scf:
        scf.wait_for_params()
        stamps = log_for(scf, 3.0)
    steps = {b - a for a, b in zip(stamps, stamps[1:], strict=False)}
    print(f"sim:// 100 Hz log: {len(stamps)} callbacks in 3 s, steps {sorted(steps)} ms")
    assert 285 <= len(stamps) <= 305
    assert steps == {10}


def test_udp_server_scan_connect_and_log(sim_fleet):
    port = free_scan_port()
    server = UdpCrtpServer(StandInCrazyflie(), port).start()
    try:
        uris = [uri for uri, _ in cflib.crtp.scan_interfaces()]
        assert server.uri in uris and "sim://0" in uris
        scf, connect_s = open_sync(server.uri)
        try:
            print(f"udp:// connect {connect_s * 1000:.1f} ms")
            assert connect_s < 1.0
            scf.wait_for_params()
            scf.cf.param.set_value("test.count", 9)
            assert wait_for(lambda: scf.cf.param.get_value("test.count") == "9", 1.0)
            stamps = log_for(scf, 2.0)
        finally:
            scf.close_link()
        steps = {b - a for a, b in zip(stamps, stamps[1:], strict=False)}
        print(f"udp:// 100 Hz log: {len(stamps)} callbacks in 2 s, steps {sorted(steps)} ms")
        assert 190 <= len(stamps) <= 205 and steps == {10}
        assert server.probes_answered >= 1
    finally:
        server.stop()


def test_ten_percent_loss_still_connects_and_logs(sim_fleet):
    faults = LinkFaults(loss=0.10, seed=3)
    sim_fleet.attach(1, StandInCrazyflie(), faults=faults)
    quality = []
    cf = Crazyflie()
    cf.link_statistics.link_quality_updated.add_callback(quality.append)
    scf = SyncCrazyflie("sim://1", cf=cf)
    started = time.monotonic()
    scf.open_link()
    connect_s = time.monotonic() - started
    try:
        scf.wait_for_params()
        stamps = log_for(scf, 2.0)
    finally:
        scf.close_link()
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    dropped = sum(gap // 10 - 1 for gap in gaps)
    print(
        f"10 % loss: connect {connect_s:.2f} s, {len(stamps)} log packets, {dropped} dropped, "
        f"link lost {faults.counters.lost[UP]} up / {faults.counters.lost[DOWN]} down"
    )
    # Data packets sit on the block's 10 ms grid. When the start command's answer is lost, cflib resends
    # the start and the block restarts on a new grid (as the firmware's timer would): one misaligned gap.
    assert all(gap > 0 for gap in gaps)
    assert sum(1 for gap in gaps if gap % 10) <= 1
    # A lost start command costs cflib a 0.2 s resend, so the block may start late: judge its span.
    expected = (stamps[-1] - stamps[0]) // 10 + 1
    assert expected >= 140
    assert 0.8 <= len(stamps) / expected <= 0.97  # about 10 % of the data packets lost
    assert faults.counters.lost[UP] > 0 and faults.counters.lost[DOWN] > 0
    # cflib's link quality: (10 - retries) * 10 with retries ~ 0.11 on average at 10 % loss.
    assert quality and 95.0 < sum(quality[-50:]) / 50 < 100.0


def watch_connection(uri: str):
    cf = Crazyflie()
    lost, connected = threading.Event(), threading.Event()
    cf.connection_lost.add_callback(lambda uri, msg: lost.set())
    cf.connected.add_callback(lambda uri: connected.set())
    cf.open_link(uri)
    assert connected.wait(2.0)
    assert cf.param._initialized.wait(2.0)  # see the note on closing in the cache test
    return cf, lost


def test_link_drop_is_detected_and_reconnect_works_on_sim(sim_fleet):
    cf, lost = watch_connection("sim://0")
    started = time.monotonic()
    sim_fleet.faults(0).drop_link()
    assert lost.wait(2.0), "cflib did not notice the link drop"
    print(f"sim:// link drop noticed after {time.monotonic() - started:.2f} s")
    cf.close_link()
    sim_fleet.faults(0).reconnect()
    cf2, _ = watch_connection("sim://0")
    cf2.close_link()


def test_link_drop_is_detected_on_udp():
    port = free_scan_port()
    server = UdpCrtpServer(StandInCrazyflie(), port).start()
    try:
        if not cflib.crtp.CLASSES:
            cflib.crtp.init_drivers()
        cf, lost = watch_connection(server.uri)
        started = time.monotonic()
        server.drop_link()
        assert lost.wait(2.0), "cflib did not notice the UDP link drop"
        print(f"udp:// link drop noticed after {time.monotonic() - started:.2f} s")
        cf.close_link()
        server.reconnect()
        cf2, _ = watch_connection(server.uri)
        cf2.close_link()
    finally:
        server.stop()


def test_commands_console_and_app_channel_through_cflib(sim_fleet):
    sim = sim_fleet.sim(0)
    console, app = [], []
    cf = Crazyflie()
    cf.console.receivedChar.add_callback(console.append)
    cf.appchannel.packet_received.add_callback(lambda data: app.append(bytes(data)))
    with SyncCrazyflie("sim://0", cf=cf) as scf:
        scf.wait_for_params()
        cf = scf.cf
        cf.supervisor.send_arming_request(True)
        cf.high_level_commander.takeoff(0.5, 2.0)
        cf.high_level_commander.go_to(0.5, 0.0, 0.5, 0.0, 2.0)
        cf.high_level_commander.land(0.0, 2.0, yaw=None)
        cf.commander.send_hover_setpoint(0.1, 0.0, 0.0, 0.4)
        cf.commander.send_notify_setpoint_stop(100)
        cf.extpos.send_extpos(1.0, 2.0, 3.0)
        cf.extpos.send_extpose(1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0)
        cf.appchannel.send_packet(b"hello")
        assert wait_for(lambda: sim.calls_named("extpose") and app, 2.0)
        assert wait_for(lambda: cf.supervisor.is_armed, 1.0)
    assert sim.calls_named("request_arming") == [("request_arming", True)]
    assert sim.calls_named("hl_takeoff") == [("hl_takeoff", 0.5, 2.0, 0.0)]
    assert sim.calls_named("hl_go_to") == [("hl_go_to", 0.5, 0.0, 0.5, 0.0, 2.0, False)]
    assert sim.calls_named("hl_land") == [("hl_land", 0.0, 2.0, None)]
    assert sim.calls_named("setpoint_hover")[0][1:] == pytest.approx((0.1, 0.0, 0.0, 0.4))
    assert sim.calls_named("notify_setpoint_stop") == [("notify_setpoint_stop", 100)]
    assert sim.calls_named("extpos") == [("extpos", 1.0, 2.0, 3.0)]
    assert app == [b"olleh"]
    assert "".join(console).startswith("SYS: Crazyflie simulator stand-in")
    # close_link sends a zero RPYT setpoint, as the real cflib does before it closes.
    assert wait_for(lambda: sim.calls_named("setpoint_rpyt"), 1.0)


def test_a_failing_simulator_call_does_not_stall_cflib(sim_fleet):
    sim = StandInCrazyflie()

    def broken_setter(value):
        raise RuntimeError("simulator bug")

    sim.variables.add_param("test", "broken", "float", lambda: 0.0, broken_setter)
    link = sim_fleet.attach(3, sim)
    with SyncCrazyflie("sim://3", cf=Crazyflie()) as scf:
        scf.wait_for_params()
        scf.cf.param.set_value("test.broken", 1.0)
        assert wait_for(lambda: link.responder.param.failed_writes == ["test.broken: simulator bug"], 1.0)
        assert scf.cf.param.get_value("test.broken") == "0.0"  # the echo carried the value it holds
        scf.cf.param.set_value("test.count", 3)
        assert wait_for(lambda: sim.values["count"] == 3, 1.0)  # cflib's parameter queue goes on
        link.responder.log.handle = None  # a bug in a port: that packet dies, the link serves on
        scf.cf.log.reset()
        assert wait_for(lambda: link.errors > 0, 1.0)
        scf.cf.param.set_value("test.count", 4)
        assert wait_for(lambda: sim.values["count"] == 4, 1.0)
    assert link.errors > 0 and isinstance(link.last_error, TypeError)
