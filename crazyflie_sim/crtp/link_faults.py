"""Faults on the simulated radio link: packet loss, delay, link drop and reconnect.

Each packet crossing the link in either direction (``UP``: client -> Crazyflie, ``DOWN``: back) is
dropped with probability ``loss`` and otherwise delivered ``delay_s + U(0, jitter_s)`` seconds later,
never before a packet sent earlier in the same direction (the radio does not reorder). While
``dropped`` is set every packet is lost, both ways: the link is down until ``reconnect()``.

Spared packets. cflib resends a request only when it registered an expected reply and the driver
``needs_resending`` (the radio and ``sim://`` drivers; cflib 0.1.34's UDP driver does not). Two packets
of the connection handshake are sent without an expected reply, so losing one of them, or its answer,
stalls the connection for good: the link-service source request (port 15, channel 1) that detects
protocol versioning, and the protocol-version request (port 13, channel 1, ``[0]``). Those, both ways,
are never dropped by ``loss`` (a link drop still takes them).

The random draws come from one ``random.Random(seed)`` so a run is reproducible for a seed.
"""

from __future__ import annotations

import random
import threading
from dataclasses import dataclass, field

from crazyflie_sim.crtp.packets import Packet, Port

UP = "up"
DOWN = "down"


def is_handshake(packet: Packet) -> bool:
    """The two packets (and their answers) cflib never resends during connection."""
    if packet.port == Port.LINK and packet.channel == 1:
        return True
    return packet.port == Port.PLATFORM and packet.channel == 1 and packet.data[:1] == b"\0"


@dataclass
class FaultCounters:
    sent: dict[str, int] = field(default_factory=lambda: {UP: 0, DOWN: 0})
    lost: dict[str, int] = field(default_factory=lambda: {UP: 0, DOWN: 0})


class LinkFaults:
    """Thread-safe fault settings and the per-packet decision (see the module docstring)."""

    def __init__(self, loss: float = 0.0, delay_s: float = 0.0, jitter_s: float = 0.0, seed: int = 0) -> None:
        self._lock = threading.Lock()
        self._rng = random.Random(seed)
        self._last_due = {UP: 0.0, DOWN: 0.0}
        self.counters = FaultCounters()
        self.dropped = False
        self.configure(loss=loss, delay_s=delay_s, jitter_s=jitter_s)

    def configure(
        self, loss: float | None = None, delay_s: float | None = None, jitter_s: float | None = None
    ):
        with self._lock:
            if loss is not None:
                if not 0.0 <= loss <= 1.0:
                    raise ValueError(f"packet loss must be between 0 and 1, got {loss}")
                self.loss = loss
            if delay_s is not None:
                if delay_s < 0:
                    raise ValueError(f"link delay must be >= 0 s, got {delay_s}")
                self.delay_s = delay_s
            if jitter_s is not None:
                if jitter_s < 0:
                    raise ValueError(f"link jitter must be >= 0 s, got {jitter_s}")
                self.jitter_s = jitter_s
        return self

    def drop_link(self) -> None:
        """All traffic stops, both ways, until reconnect()."""
        self.dropped = True

    def reconnect(self) -> None:
        self.dropped = False

    def deliver_at(self, direction: str, packet: Packet, now: float) -> float | None:
        """When the packet arrives at the other end (wall-clock seconds), or None if it is lost."""
        with self._lock:
            self.counters.sent[direction] += 1
            lost = self.dropped or (
                self.loss > 0.0 and not is_handshake(packet) and self._rng.random() < self.loss
            )
            if lost:
                self.counters.lost[direction] += 1
                return None
            due = now + self.delay_s + (self._rng.uniform(0.0, self.jitter_s) if self.jitter_s else 0.0)
            due = max(due, self._last_due[direction])
            self._last_due[direction] = due
            return due

    def transfer_retries(self, attempts: int = 4) -> int | None:
        """One radio transfer with automatic retries: how many retries it took, None if none was acked."""
        if self.dropped:
            return None
        with self._lock:
            for retry in range(attempts):
                if self._rng.random() >= self.loss:
                    return retry
        return None
