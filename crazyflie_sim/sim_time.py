"""Time for the simulator: real time when a cflib client is attached, lock-step when headless.

``RealtimeRunner`` steps a ``SimCrazyflie`` in a background thread so that its clock follows the wall
clock: every wake-up it computes the simulator time that should have been reached
(``sim_t0 + (wall - wall_t0)``) and steps until it gets there, however many ticks that takes (catching up
in bursts after a stall, never drifting). Each ``step`` holds the simulator's lock for one tick, so
commands from cflib's thread interleave between ticks.

Headless runs never sleep: ``SimClock`` offers ``time()``/``sleep()`` on the simulator's clock (a script
written against a clock runs as fast as the machine allows, reproducibly for a seed), and ``run_until``
steps until a condition holds.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Protocol

TICK_S = 0.001


logger = logging.getLogger(__name__)


class Steppable(Protocol):
    @property
    def time_s(self) -> float: ...

    def step(self) -> None: ...


class RealtimeRunner:
    def __init__(self, sim: Steppable, wake_interval_s: float = 0.002) -> None:
        self.sim = sim
        self.wake_interval_s = wake_interval_s
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.max_lag_s = 0.0  # the largest time the simulator was behind the wall clock (for diagnostics)
        self.error: BaseException | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> RealtimeRunner:
        if self.running:
            return self
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sim-realtime", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def __enter__(self) -> RealtimeRunner:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def _run(self) -> None:
        wall_t0 = time.monotonic()
        sim_t0 = self.sim.time_s
        try:
            while not self._stop.is_set():
                target = sim_t0 + (time.monotonic() - wall_t0)
                lag = target - self.sim.time_s
                if lag > self.max_lag_s:
                    self.max_lag_s = lag
                while self.sim.time_s + TICK_S <= target + 1e-9 and not self._stop.is_set():
                    self.sim.step()
                self._stop.wait(self.wake_interval_s)
        except Exception as err:
            # Surfaced to the owner through .error and logged as one line: a traceback from this thread
            # would land on the TUI's screen (its stderr is the terminal).
            self.error = err
            logger.error("the simulated Crazyflie stopped: %s", err)


class SimClock:
    """A clock that is the simulator: ``sleep`` advances it (headless, faster than real time)."""

    def __init__(self, sim: Steppable) -> None:
        self.sim = sim

    def time(self) -> float:
        return self.sim.time_s

    def sleep(self, seconds: float) -> None:
        end = self.sim.time_s + seconds
        while self.sim.time_s + TICK_S <= end + 1e-9:
            self.sim.step()


def run_until(sim: Steppable, predicate: Callable[[], bool], timeout_sim_s: float) -> bool:
    """Step until ``predicate()`` is true (checked after every tick) or ``timeout_sim_s`` of simulator time
    has passed. Returns whether the predicate became true."""
    end = sim.time_s + timeout_sim_s
    while sim.time_s < end:
        sim.step()
        if predicate():
            return True
    return False
