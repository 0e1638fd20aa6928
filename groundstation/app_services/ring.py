"""Fixed-size ring buffers of samples for live plots.

A ``RingBuffer`` of capacity ``N`` holds the last ``N`` rows of ``C`` float channels in a preallocated
``(N, C)`` array; appending row ``k`` writes index ``k mod N``. ``latest()`` returns the rows in time order
(oldest first) as a copy, so a reader on another thread never sees a half-written plot. Appending costs
O(1) and never allocates; drawing reads at most ``N`` rows, whatever the sample rate.
"""

from __future__ import annotations

import threading

import numpy as np


class RingBuffer:
    def __init__(self, channels: tuple[str, ...], capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"a ring buffer needs a capacity of at least 1, got {capacity}")
        self.channels = tuple(channels)
        self.capacity = capacity
        self._data = np.full((capacity, len(self.channels)), np.nan)
        self._count = 0
        self._lock = threading.Lock()

    @property
    def total(self) -> int:
        """How many rows were ever appended (the buffer keeps the last ``capacity``)."""
        return self._count

    def append(self, row: dict[str, float]) -> None:
        values = [float(row.get(name, np.nan)) for name in self.channels]
        with self._lock:
            self._data[self._count % self.capacity] = values
            self._count += 1

    def latest(self) -> dict[str, np.ndarray]:
        """The kept rows, oldest first, one array per channel (copies)."""
        with self._lock:
            n = min(self._count, self.capacity)
            start = self._count % self.capacity if self._count > self.capacity else 0
            order = (np.arange(n) + start) % self.capacity
            rows = self._data[order].copy()
        return {name: rows[:, i] for i, name in enumerate(self.channels)}
