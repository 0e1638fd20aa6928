"""The simulated radio link between one client and one simulated Crazyflie.

A single service thread owns the responder: it takes packets from the client (after the link's faults),
answers them, polls the responder for what the Crazyflie sends by itself (log data on the simulator clock,
console, app channel) and hands every outgoing packet, after the faults again, to the client's delivery
callable. Packets wait in one time-ordered queue, so a delay is a due time, never a sleeping thread.

Every packet from the client that reaches the Crazyflie (null packets included, as the firmware's radio
link counts every packet it receives) is reported to it with ``heard_from_ground``: the Crazyflie's own
view of whether the link is up (``SimCrazyflie.radio_connected``, the firmware's ``crtpIsConnected``).
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time
from collections.abc import Callable

from crazyflie_sim.crtp.link_faults import DOWN, UP, LinkFaults
from crazyflie_sim.crtp.packets import Packet
from crazyflie_sim.crtp.responder import CrtpResponder
from crazyflie_sim.crtp.target import SimTarget

Deliver = Callable[[Packet], None]
IDLE_POLL_S = 0.01  # console / app channel latency when no log block runs
LOG_POLL_S = 0.001  # how late, at most, a log packet leaves after its period boundary


class SimLink:
    def __init__(self, sim: SimTarget, faults: LinkFaults | None = None) -> None:
        self.sim = sim
        self.responder = CrtpResponder(sim)
        self.faults = faults if faults is not None else LinkFaults()
        self._deliver: Deliver | None = None
        self._queue: list[tuple[float, int, str, Packet]] = []
        self._order = itertools.count()
        self._wake = threading.Condition()
        self._stop = False
        self._thread: threading.Thread | None = None
        self._pending_calls: list[Callable[[], None]] = []
        self.received = 0  # packets the responder handled
        self.sent = 0  # packets handed to the client
        self.errors = 0  # packets whose handling raised (the link keeps serving; see last_error)
        self.last_error: BaseException | None = None

    # -- client side -------------------------------------------------------------------------------
    def attach(self, deliver: Deliver) -> None:
        with self._wake:
            self._deliver = deliver
        self.start()

    def detach(self) -> None:
        with self._wake:
            self._deliver = None
            # What the client sent still reaches the Crazyflie (cflib's last zero setpoint); answers die.
            self._queue = [item for item in self._queue if item[2] == UP]
            heapq.heapify(self._queue)
            self._wake.notify()
        self._call_in_service(self.responder.client_lost)

    def heard_from_ground(self) -> None:
        """A packet from the ground reached the Crazyflie (calls the optional ``radio_packet_received``)."""
        mark = getattr(self.sim, "radio_packet_received", None)
        if mark is not None:
            mark()

    def send(self, packet: Packet) -> None:
        """A packet from the client; it reaches the responder after the uplink's faults."""
        due = self.faults.deliver_at(UP, packet, time.monotonic())
        if due is None:
            return
        with self._wake:
            heapq.heappush(self._queue, (due, next(self._order), UP, packet))
            self._wake.notify()

    # -- lifetime ----------------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="sim-crtp-link", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    # -- service thread ----------------------------------------------------------------------------
    def _call_in_service(self, function: Callable[[], None]) -> None:
        with self._wake:
            self._pending_calls.append(function)
            self._wake.notify()

    def _emit(self, packets: list[Packet], now: float) -> None:
        for packet in packets:
            due = self.faults.deliver_at(DOWN, packet, now)
            if due is not None:
                heapq.heappush(self._queue, (due, next(self._order), DOWN, packet))

    def _run(self) -> None:
        while True:
            with self._wake:
                if self._stop:
                    return
                calls, self._pending_calls = self._pending_calls, []
                now = time.monotonic()
                ready = []
                while self._queue and self._queue[0][0] <= now:
                    ready.append(heapq.heappop(self._queue))
                deliver = self._deliver
            for function in calls:
                function()
            for _, _, direction, packet in ready:
                if direction == UP:
                    self.received += 1
                    self.heard_from_ground()
                    replies = self._safely(lambda packet=packet: self.responder.handle(packet))
                    with self._wake:
                        self._emit(replies, now)
                elif deliver is not None:
                    self.sent += 1
                    deliver(packet)
            if deliver is not None:
                outgoing = self._safely(self.responder.poll)
                with self._wake:
                    self._emit(outgoing, time.monotonic())
            self._sleep_until_due(deliver is not None)

    def _safely(self, produce: Callable[[], list[Packet]]) -> list[Packet]:
        # A simulator error on one packet or poll must not kill the link: the firmware would go on.
        try:
            return produce()
        except Exception as exc:  # noqa: BLE001 - counted and kept for the owner
            self.errors += 1
            self.last_error = exc
            return []

    def _sleep_until_due(self, attached: bool) -> None:
        with self._wake:
            if self._stop or self._pending_calls:
                return
            timeout = LOG_POLL_S if attached and self.responder.log.next_due_ms() is not None else IDLE_POLL_S
            if self._queue:
                timeout = min(timeout, max(0.0, self._queue[0][0] - time.monotonic()))
            if timeout > 0:
                self._wake.wait(timeout)
