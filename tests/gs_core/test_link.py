"""The link: event hand-over, cflib's prints kept off the terminal, timeouts, scan, and the simulator."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from groundstation.crazyflie import link as link_module
from groundstation.crazyflie.events import Battery, EventBus, LinkEvent, LinkQuality
from groundstation.crazyflie.link import LinkError, cflib_output_to_log, connect, scan


def test_event_bus_hands_over_from_many_threads_in_order():
    bus = EventBus()

    def publish(thread: int) -> None:
        for i in range(500):
            bus.publish((thread, i))

    threads = [threading.Thread(target=publish, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    events = bus.drain()
    assert len(events) == 2000 and bus.dropped == 0
    for k in range(4):
        assert [i for thread, i in events if thread == k] == list(range(500))
    assert bus.get(timeout_s=0.01) is None


def test_event_bus_drops_the_oldest_when_full():
    bus = EventBus(capacity=3)
    for i in range(5):
        bus.publish(i)
    assert bus.drain() == [2, 3, 4] and bus.dropped == 2


def test_cflib_prints_go_to_the_log_not_the_terminal(capsys, caplog):
    with caplog.at_level("INFO", logger="groundstation.crazyflie.link"), cflib_output_to_log() as output:
        print("Cannot find a Crazyradio Dongle")
    assert capsys.readouterr().out == ""
    assert output.lines == ["Cannot find a Crazyradio Dongle"]
    assert "Cannot find a Crazyradio Dongle" in caplog.text


def test_scan_without_radio_or_usb_reports_what_it_could_not_probe(capsys):
    result = scan()
    assert capsys.readouterr().out == ""
    assert all("://" in uri for uri in result.uris)
    assert any(note.startswith("radio") for note in result.notes)  # this machine has no Crazyradio


def test_connect_to_a_silent_port_fails_within_the_timeout(monkeypatch):
    # The failed link is closed on a thread of its own (cflib's UDP close joins its threads for ~2 s),
    # so the caller waits only for the timeout: assert that the close was handed off, not how long
    # the machine took.
    handed_off = []
    real_close = link_module._close_in_background
    monkeypatch.setattr(
        link_module,
        "_close_in_background",
        lambda cf: (handed_off.append(threading.current_thread()), real_close(cf)),
    )
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))  # bound, so no ICMP refusal: packets vanish like a dead Crazyflie's
    port = silent.getsockname()[1]
    bus = EventBus()
    try:
        with pytest.raises(LinkError, match=rf"no answer from udp://127.0.0.1:{port} within 1.5 s"):
            connect(f"udp://127.0.0.1:{port}", timeout_s=1.5, bus=bus, use_cache=False)
    finally:
        silent.close()
    assert handed_off == [threading.current_thread()]
    assert isinstance(bus.drain()[0], LinkEvent)


def test_connect_to_a_closed_port_says_why():
    closed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    closed.bind(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()
    with pytest.raises(LinkError, match=rf"cannot connect to udp://127.0.0.1:{port}: .*Connection refused"):
        connect(f"udp://127.0.0.1:{port}", timeout_s=3.0, use_cache=False)


def test_radio_without_a_dongle_is_a_clear_error(capsys):
    with pytest.raises(LinkError, match="Crazyradio"):
        connect("radio://0/80/2M", timeout_s=2.0, use_cache=False)
    assert "Crazyradio" not in capsys.readouterr().out


def test_sim_link_connects_reports_battery_and_quality_and_reconnects(simulator, tmp_path):
    bus = EventBus()
    link = connect("sim://0", timeout_s=30.0, bus=bus, cache_dir=tmp_path)
    try:
        assert "vbat" in link.cf.log.toc.toc["pm"]
        assert link.start_battery(period_ms=100)
        deadline = time.monotonic() + 5.0
        kinds: set[type] = set()
        while time.monotonic() < deadline and not {Battery, LinkQuality} <= kinds:
            event = bus.get(timeout_s=0.5)
            if event is not None:
                kinds.add(type(event))
                if isinstance(event, Battery):
                    assert 3.0 < event.volts < 4.5
        assert {Battery, LinkQuality} <= kinds
        assert list(tmp_path.glob("*.json"))  # the TOC was cached: the reconnect reads it
        link = link.reconnect()
        assert any(isinstance(e, LinkEvent) and e.state == "connected" for e in bus.drain())
    finally:
        link.close()
