"""LinkFaults decisions, SimLink delays and the UDP server's probe answer, without cflib."""

from __future__ import annotations

import queue
import socket
import time

import pytest
from sim_link_stand_in import StandInCrazyflie, wait_for

from crazyflie_sim.crtp.link_faults import DOWN, UP, LinkFaults, is_handshake
from crazyflie_sim.crtp.packets import Packet, Port
from crazyflie_sim.crtp.radio_link import SimLink
from crazyflie_sim.crtp.udp_server import UdpCrtpServer

HANDSHAKE = [Packet(Port.LINK, 1, b"\0"), Packet(Port.PLATFORM, 1, b"\0")]


def test_handshake_packets_are_spared_from_loss_but_not_from_a_drop():
    faults = LinkFaults(loss=1.0)
    assert all(is_handshake(p) for p in HANDSHAKE)
    assert not is_handshake(Packet(Port.PLATFORM, 1, b"\x01"))
    assert all(faults.deliver_at(UP, p, 0.0) is not None for p in HANDSHAKE)
    assert faults.deliver_at(UP, Packet(Port.PARAM, 1, b"\0\0"), 0.0) is None
    faults.drop_link()
    assert all(faults.deliver_at(DOWN, p, 0.0) is None for p in HANDSHAKE)
    assert faults.transfer_retries() is None
    faults.reconnect()
    faults.configure(loss=0.0)
    assert faults.transfer_retries() == 0


def test_loss_rate_delay_jitter_and_order_are_as_configured():
    faults = LinkFaults(loss=0.25, delay_s=0.01, jitter_s=0.02, seed=11)
    packet = Packet(Port.LOG, 2, b"\x01\0\0\0")
    dues = [faults.deliver_at(DOWN, packet, i * 0.001) for i in range(4000)]
    delivered = [d for d in dues if d is not None]
    assert len(delivered) / len(dues) == pytest.approx(0.75, abs=0.03)
    assert faults.counters.lost[DOWN] == len(dues) - len(delivered)
    assert delivered == sorted(delivered)  # never reordered
    delays = [d - i * 0.001 for i, d in enumerate(dues) if d is not None]
    assert min(delays) >= 0.01 and max(delays) <= 0.03 + 0.002


def test_bad_fault_settings_are_refused():
    with pytest.raises(ValueError, match="between 0 and 1"):
        LinkFaults(loss=1.5)
    with pytest.raises(ValueError, match=">= 0 s"):
        LinkFaults(delay_s=-1.0)


def test_link_delay_holds_each_direction():
    link = SimLink(StandInCrazyflie(), LinkFaults(delay_s=0.05))
    arrived: queue.Queue = queue.Queue()
    link.attach(lambda p: arrived.put((time.monotonic(), p)))
    try:
        time.sleep(0.02)
        while not arrived.empty():  # the boot console text
            arrived.get()
        sent = time.monotonic()
        link.send(Packet(Port.LINK, 0, b"ping"))
        when, echo = arrived.get(timeout=1.0)
        while echo.port != Port.LINK:
            when, echo = arrived.get(timeout=1.0)
        assert echo.data == b"ping"
        assert 0.1 <= when - sent < 0.2
    finally:
        link.stop()


def test_udp_server_answers_probes_without_taking_them_as_client():
    server = UdpCrtpServer(StandInCrazyflie(), _free_port()).start()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.settimeout(1.0)
    try:
        probe.sendto(b"\xff", ("127.0.0.1", server.port))
        answer, _ = probe.recvfrom(64)
        assert answer == b"\xff" and server.client is None
        probe.sendto(bytes([0xF0 | 1, 0]), ("127.0.0.1", server.port))  # link source request
        source, _ = probe.recvfrom(64)
        assert source[0] == 0xF1 and source[1:19] == b"Bitcraze Crazyflie" and len(source) == 31
        assert server.client[1] == probe.getsockname()[1]
        probe.sendto(b"", ("127.0.0.1", server.port))
        probe.sendto(bytes(40), ("127.0.0.1", server.port))
        assert wait_for(lambda: server.malformed == 2, 1.0)
    finally:
        probe.close()
        server.stop()


def _free_port() -> int:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    return port
