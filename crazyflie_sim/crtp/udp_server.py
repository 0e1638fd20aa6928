"""``udp://127.0.0.1:PORT``: the simulated Crazyflie as a UDP server for cflib 0.1.34's UDP driver.

Wire format (cflib ``udpdriver.py``): one CRTP packet per datagram, the header byte then 0-30 payload
bytes, nothing else; the server answers to the address the client's datagrams come from. cflib finds
servers by sending a single ``0xFF`` byte (a null packet) to ports 19850-19859 of 127.0.0.1 and
waiting 0.1 s for any datagram back: every null packet is answered with a null packet ``0xFF`` to its
sender, which does not make the sender the client (the firmware never hands a null packet to a port).

The client is the address of the latest non-null datagram. When it has sent nothing for
``CLIENT_TIMEOUT_S`` (cflib pings every 0.1 s while connected) it is gone: the Crazyflie frees its log
blocks, as the firmware does when the radio link goes quiet.

cflib's UDP driver never resends and has no timeout: a silent link would never be noticed. A link drop
therefore closes the server's socket, as a dead simulator would, so the client's next datagram draws an
ICMP port-unreachable, which the UDP driver reports through cflib's link-error callback
(``connection_lost``). ``reconnect()`` binds the same port again.

Every datagram from the client reaches the Crazyflie as a received radio packet
(``SimLink.heard_from_ground``; null packets too, when they come from the client).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable

from crazyflie_sim.crtp.link_faults import LinkFaults
from crazyflie_sim.crtp.packets import NULL_HEADER, Packet, is_null_header
from crazyflie_sim.crtp.radio_link import SimLink
from crazyflie_sim.crtp.target import SimTarget

BASE_PORT = 19850
CLIENT_TIMEOUT_S = 2.0
LOOPBACK = "127.0.0.1"


class UdpCrtpServer:
    def __init__(
        self,
        sim: SimTarget,
        port: int = BASE_PORT,
        faults: LinkFaults | None = None,
        on_client: Callable[[tuple[str, int]], None] | None = None,
    ) -> None:
        self.link = SimLink(sim, faults)
        self.port = port
        self._on_client = on_client
        self._client: tuple[str, int] | None = None
        self._last_heard = 0.0
        self._sock: socket.socket | None = None
        self._sock_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.malformed = 0
        self.probes_answered = 0

    @property
    def uri(self) -> str:
        return f"udp://{LOOPBACK}:{self.port}"

    @property
    def client(self) -> tuple[str, int] | None:
        return self._client

    def _bind(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((LOOPBACK, self.port))
        except OSError as exc:
            sock.close()
            raise OSError(f"cannot serve the simulator on {LOOPBACK}:{self.port}: {exc.strerror}") from exc
        with self._sock_lock:
            self._sock = sock

    def start(self) -> UdpCrtpServer:
        self._bind()
        self.link.start()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"sim-udp-{self.port}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._close_socket()
        self.link.stop()

    def drop_link(self) -> None:
        """All traffic stops and the port closes (see the module docstring)."""
        self.link.faults.drop_link()
        self._close_socket()
        self._forget_client()

    def reconnect(self) -> None:
        self.link.faults.reconnect()
        if self._sock is None:
            self._bind()

    def _close_socket(self) -> None:
        with self._sock_lock:
            sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()

    def _forget_client(self) -> None:
        if self._client is not None:
            self._client = None
            self.link.detach()

    def _send_to_client(self, packet: Packet) -> None:
        client, sock = self._client, self._sock
        if client is None or sock is None:
            return
        try:
            sock.sendto(packet.to_bytes(), client)
        except OSError:
            pass  # the client went away; the timeout forgets it

    def _run(self) -> None:
        while not self._stop.is_set():
            sock = self._sock
            if sock is None:
                self._stop.wait(0.05)
                continue
            try:
                readable, _, _ = select.select([sock], [], [], 0.1)
                if not readable:
                    self._check_client_timeout()
                    continue
                raw, address = sock.recvfrom(64)
            except (OSError, ValueError):
                continue  # the socket was closed under us by drop_link()
            self._datagram(raw, address, sock)

    def _check_client_timeout(self) -> None:
        if self._client is not None and time.monotonic() - self._last_heard > CLIENT_TIMEOUT_S:
            self._forget_client()

    def _datagram(self, raw: bytes, address: tuple[str, int], sock: socket.socket) -> None:
        if not raw or len(raw) > 31:
            self.malformed += 1
            return
        if is_null_header(raw[0]):
            if address == self._client:
                self.link.heard_from_ground()
            try:
                sock.sendto(bytes((NULL_HEADER,)), address)
                self.probes_answered += 1
            except OSError:
                pass
            return
        if address != self._client:
            self._forget_client()
            self._client = address
            self.link.attach(self._send_to_client)
            if self._on_client is not None:
                self._on_client(address)
        self._last_heard = time.monotonic()
        self.link.send(Packet.from_bytes(raw))
