"""Headless speed of the simulator with the stock PID: ``python -m groundstation.sim.bench``.

Takes off to 1 m with the high-level commander, then measures hover (``--seconds`` of simulator time)
and prints simulated seconds per wall-clock second.
"""

from __future__ import annotations

import argparse
import time

from groundstation.sim.firmware.crazyflie import SimCrazyflie


def measure(seconds: float = 10.0, seed: int = 0) -> tuple[float, float]:
    """Simulated seconds per wall second and per CPU second of this process while hovering with the stock
    PID (on a shared machine the second one says what an idle core would give)."""
    cf = SimCrazyflie(seed=seed)
    cf.advance(0.5)
    cf.hl_takeoff(1.0, 2.0)
    cf.advance(3.0)
    wall, cpu = time.perf_counter(), time.process_time()
    cf.advance(seconds)
    return seconds / (time.perf_counter() - wall), seconds / max(time.process_time() - cpu, 1e-9)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds to time (default 10)")
    args = parser.parse_args(argv)
    wall, cpu = measure(args.seconds)
    print(f"simulator speed: {wall:.1f} x real time per wall second, {cpu:.1f} x per CPU second")
    print("(stock PID, hover, headless, 1 kHz physics, one thread)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
