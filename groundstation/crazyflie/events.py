"""Thread-safe hand-over of what cflib reports, from its threads to the one that consumes it.

cflib calls its callbacks (connected, link quality, log data, ...) on its own threads. The core never
acts on them there: each callback only ``publish``es an event into the link's ``EventBus``, a bounded
FIFO queue, and the consumer (CLI loop, flight runner, TUI worker) takes events out with ``get`` or
``drain`` on its own thread. There is one bus per link and no global state. When the consumer falls
behind and the queue is full, the oldest event is dropped and counted in ``dropped``, so a stalled
consumer cannot grow memory without bound and a reader can tell that it missed events.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, field

DEFAULT_CAPACITY = 10_000


@dataclass(frozen=True)
class LinkEvent:
    """A change of the link's state: connecting, connected, failed, lost, disconnected."""

    state: str
    uri: str
    message: str = ""
    time_s: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class LinkQuality:
    """The radio's link quality (percent of packets acknowledged; radio links only) or the round-trip
    latency (95th percentile of cflib's pings, ms; every link), whichever cflib just updated."""

    uri: str
    percent: float | None = None
    latency_ms: float | None = None
    time_s: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class Battery:
    uri: str
    volts: float
    time_s: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class LogData:
    """One packet of one log block as cflib delivered it (24-bit firmware timestamp in ms)."""

    block: str
    timestamp_ms: int
    values: dict[str, float]
    received_s: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class LogError:
    block: str
    message: str
    time_s: float = field(default_factory=time.monotonic)


class EventBus:
    """A bounded FIFO of events, safe to publish into from any thread."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        self._queue: queue.Queue = queue.Queue(maxsize=capacity)
        self._lock = threading.Lock()
        self.dropped = 0

    def publish(self, event: object) -> None:
        with self._lock:  # makes drop-oldest-then-put atomic against other publishers
            while True:
                try:
                    self._queue.put_nowait(event)
                    return
                except queue.Full:
                    try:
                        self._queue.get_nowait()
                        self.dropped += 1
                    except queue.Empty:
                        pass

    def get(self, timeout_s: float | None = None) -> object | None:
        """The next event, waiting up to ``timeout_s`` (forever if None); None when none came."""
        try:
            return self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def drain(self) -> list[object]:
        """Every event queued now, oldest first, without waiting."""
        events = []
        while True:
            try:
                events.append(self._queue.get_nowait())
            except queue.Empty:
                return events
