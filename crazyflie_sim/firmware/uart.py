"""A simulated UART: a one-way byte stream with wire time, for a rate stage that talks to a deck.

A byte written at simulator time ``t`` becomes readable at ``t + latency_s + n * 10 / baud`` where ``n``
is its position in the burst (8N1: ten bit times per byte, back to back after the previous byte left).
Reading never waits: ``read(t)`` returns the bytes that have arrived by ``t``. Use two, one per direction.
"""

from __future__ import annotations

from collections import deque


class SimUart:
    def __init__(self, baud: int = 1_000_000, latency_s: float = 0.0) -> None:
        if baud <= 0:
            raise ValueError(f"SimUart: baud must be positive, got {baud}")
        self.byte_time = 10.0 / baud
        self.latency = latency_s
        self._line_free_at = 0.0  # when the transmitter finishes the bytes already queued
        self._queue: deque[tuple[float, int]] = deque()

    def write(self, data: bytes, t: float) -> None:
        start = max(t, self._line_free_at)
        for k, byte in enumerate(data):
            self._queue.append((start + (k + 1) * self.byte_time + self.latency, byte))
        self._line_free_at = start + len(data) * self.byte_time

    def read(self, t: float) -> bytes:
        out = bytearray()
        queue = self._queue
        while queue and queue[0][0] <= t + 1e-12:
            out.append(queue.popleft()[1])
        return bytes(out)

    def pending(self) -> int:
        return len(self._queue)
