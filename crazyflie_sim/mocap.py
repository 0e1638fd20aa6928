"""A motion-capture system for a simulated Crazyflie: its ground-truth position sent over cflib.

A real lab streams the rigid body's position to the Crazyflie (``cf.extpos.send_extpos``) at ~100 Hz and
the Kalman estimator fuses it; ``TruthMocap`` does the same with the simulator's true position, through the
same cflib call and radio path, so a program flies a simulated Crazyflie exactly as it would a real one in a
motion-capture room."""

from __future__ import annotations

import threading


class TruthMocap:
    """``with TruthMocap(cf, sim):`` streams ``sim.true_state().position`` to ``cf`` every ``period_s``."""

    def __init__(self, cf, sim, period_s: float = 0.01) -> None:
        self._cf, self._sim, self._period_s = cf, sim, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="truth-mocap", daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self._period_s):
            self._cf.extpos.send_extpos(*self._sim.true_state().position)

    def __enter__(self) -> TruthMocap:
        self._thread.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stop.set()
        self._thread.join()
