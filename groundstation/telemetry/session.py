"""Running log blocks on a connected Crazyflie and merging their packets into samples.

Timestamps: each log packet carries the firmware's millisecond tick in 24 bits, which wraps every
2^24 ms (4 h 39 min). ``unwrap(previous, raw)`` returns the unwrapped time closest after ``previous``:
``previous + ((raw - previous) mod 2^24)``, so time never runs backwards across a wrap.

Counters per block, with period ``P`` and consecutive unwrapped stamps ``t_k``: ``dropped`` adds
``round((t_k - t_{k-1}) / P) - 1`` for each gap longer than 1.5 P (packets the firmware sent that never
arrived); ``late`` counts packets whose stamp is not after the previous one. Delay: with host receive
time ``h_k``, the offset ``o_k = h_k - t_k``; its running minimum ``o_min`` is the best estimate of the
clock offset plus the fastest transit, and ``delay_k = o_k - o_min`` is how much later than the fastest
packet this one came (``max_delay_ms``, ``mean_delay_ms``).

Merging: every packet updates the latest value of its variables; a ``MergedSample`` is emitted for
each packet of the *lead* block (the first), holding the latest value of every variable (NaN until its
block first arrives) and each block's last stamp, so slower or later blocks are sample-and-hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cflib.crazyflie.log import LogConfig

from groundstation.crazyflie.events import EventBus, LogData, LogError
from groundstation.telemetry.log_config import BlockPlan, ResolvedConfig

WRAP_MS = 1 << 24


def unwrap(previous_ms: int | None, raw_ms: int) -> int:
    """The 24-bit stamp ``raw_ms`` unwrapped against the last unwrapped stamp (None for the first)."""
    if previous_ms is None:
        return raw_ms
    return previous_ms + ((raw_ms - previous_ms) % WRAP_MS)


@dataclass
class BlockCounters:
    period_ms: int
    received: int = 0
    dropped: int = 0
    late: int = 0
    last_ms: int | None = None
    _raw_last: int | None = None
    _min_offset_ms: float = math.inf
    _delay_sum_ms: float = 0.0
    max_delay_ms: float = 0.0

    @property
    def mean_delay_ms(self) -> float:
        return self._delay_sum_ms / self.received if self.received else 0.0

    def update(self, raw_ms: int, received_s: float) -> int | None:
        """Account for one packet; returns its unwrapped stamp, or None when it came late (out of order)."""
        self.received += 1
        if self._raw_last is not None and (raw_ms - self._raw_last) % WRAP_MS > WRAP_MS // 2:
            self.late += 1  # a stamp behind the last one: reordered or repeated, not a wrap
            return None
        stamp = unwrap(self.last_ms, raw_ms)
        if self.last_ms is not None:
            gap = stamp - self.last_ms
            if gap == 0:
                self.late += 1
                return None
            if gap > 1.5 * self.period_ms:
                self.dropped += round(gap / self.period_ms) - 1
        self.last_ms, self._raw_last = stamp, raw_ms
        offset = received_s * 1000.0 - stamp
        self._min_offset_ms = min(self._min_offset_ms, offset)
        delay = offset - self._min_offset_ms
        self._delay_sum_ms += delay
        self.max_delay_ms = max(self.max_delay_ms, delay)
        return stamp


@dataclass(frozen=True)
class MergedSample:
    time_ms: int
    values: dict[str, float]
    stamps_ms: dict[str, int | None]


@dataclass
class SampleMerger:
    """Pure state of the merge (see the module docstring); feed it LogData, get MergedSamples."""

    blocks: tuple[BlockPlan, ...]
    counters: dict[str, BlockCounters] = field(default_factory=dict)
    latest: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for block in self.blocks:
            self.counters.setdefault(block.name, BlockCounters(block.period_ms))
            for name, _ in block.variables:
                self.latest.setdefault(name, math.nan)

    def feed(self, data: LogData) -> MergedSample | None:
        counters = self.counters.get(data.block)
        if counters is None:
            return None
        stamp = counters.update(data.timestamp_ms, data.received_s)
        if stamp is None:
            return None
        for name, value in data.values.items():
            if name in self.latest:
                self.latest[name] = float(value)
        if data.block != self.blocks[0].name:
            return None
        return MergedSample(stamp, dict(self.latest), {n: c.last_ms for n, c in self.counters.items()})


class LogSession:
    """Starts a resolved configuration's blocks on a connected cflib ``Crazyflie``.

    cflib calls the data callbacks on its own thread; they only publish ``LogData`` on ``bus``. The
    consumer calls ``pump()`` on its own thread to turn what arrived into ``MergedSample``s.
    """

    def __init__(self, cf, resolved: ResolvedConfig, bus: EventBus | None = None) -> None:
        self.cf = cf
        self.resolved = resolved
        self.bus = bus if bus is not None else EventBus()
        self.merger = SampleMerger(resolved.blocks)
        self._configs: list[LogConfig] = []
        self.errors: list[str] = []
        self.other_events: list[object] = []

    def start(self) -> None:
        bus = self.bus
        for block in self.resolved.blocks:
            config = LogConfig(name=block.name, period_in_ms=block.period_ms)
            for name, fetch in block.variables:
                config.add_variable(name, fetch)
            config.data_received_cb.add_callback(
                lambda stamp, data, conf: bus.publish(LogData(conf.name, int(stamp), dict(data)))
            )
            config.error_cb.add_callback(lambda conf, message: bus.publish(LogError(conf.name, str(message))))
            self.cf.log.add_config(config)
            config.start()
            self._configs.append(config)

    def pump(self) -> list[MergedSample]:
        """Merge every event that arrived; other events on the bus are kept in ``other_events``."""
        samples = []
        for event in self.bus.drain():
            if isinstance(event, LogData):
                sample = self.merger.feed(event)
                if sample is not None:
                    samples.append(sample)
            elif isinstance(event, LogError):
                self.errors.append(f"log block {event.block}: {event.message}")
            else:
                self.other_events.append(event)
        return samples

    def stop(self) -> None:
        for config in self._configs:
            try:
                config.delete()
            except Exception:  # noqa: BLE001 - the link may already be gone; nothing left to stop
                pass
        self._configs.clear()
