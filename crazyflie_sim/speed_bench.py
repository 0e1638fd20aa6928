"""Headless speed of the simulator: ``python -m crazyflie_sim.speed_bench [--deck] [--json]``.

Takes off to 1 m with the high-level commander, then times hover (``--seconds`` of simulator time) and
prints simulated seconds per wall-clock second and per CPU second of this process. ``--deck`` also times
the same hover with the SNN deck in the loop behind the firmware patch (the SNN driving roll and pitch,
the project's default model when it exists), with ``deck_sim`` in lock step over its UART pty and with
the deck's code in this process (``snn_deck/inproc.py``, the same bits), and prints all figures as one
JSON object; deck_sim's CPU time (read from /proc) is reported beside this process's, since the deck
computes on the other core while the simulator steps. On a shared machine the wall figures depend on the load
(reported as ``load_average``); the CPU figures say what idle cores would give.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig


def _process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of another process (0 when /proc cannot tell)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _hover(cf: SimCrazyflie, seconds: float, deck_pid: int | None = None) -> dict:
    cf.advance(0.5)
    if cf.patch is not None and cf.patch.port is not None:
        cf.variables.find_param("snn_ctl.enable").set(1)
    cf.hl_takeoff(1.0, 2.0)
    cf.advance(3.0)
    deck_cpu0 = _process_cpu_s(deck_pid) if deck_pid else 0.0
    wall, cpu = time.perf_counter(), time.process_time()
    cf.advance(seconds)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    result = {
        "x_realtime_wall": round(seconds / wall, 2),
        "x_realtime_cpu": round(seconds / max(cpu, 1e-9), 2),
        "wall_ms_per_sim_s": round(wall / seconds * 1000, 2),
        "cpu_ms_per_sim_s": round(cpu / seconds * 1000, 2),
    }
    if deck_pid:
        deck_cpu = _process_cpu_s(deck_pid) - deck_cpu0
        result["deck_sim_cpu_ms_per_sim_s"] = round(deck_cpu / seconds * 1000, 2)
        result["x_realtime_cpu_both_processes"] = round(seconds / max(cpu + deck_cpu, 1e-9), 2)
    if cf.patch is not None:
        result["snn_active"] = cf.patch.active_mask  # 3: the SNN flew roll and pitch
    return result


def measure(seconds: float = 10.0, seed: int = 0) -> tuple[float, float]:
    """Simulated seconds per wall second and per CPU second of this process while hovering with the stock
    PID (on a shared machine the second one says what an idle core would give)."""
    r = _hover(SimCrazyflie(seed=seed), seconds)
    return r["x_realtime_wall"], r["x_realtime_cpu"]


def measure_deck(seconds: float = 10.0, seed: int = 0) -> dict:
    """Hover timings in one run: the stock PID, the SNN on deck_sim in lock step (over its UART pty) and
    the SNN on the deck's code in this process (lock step, the same bits)."""
    from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights

    weights = default_weights()
    result: dict = {"simulated_s": seconds, "stock_pid": _hover(SimCrazyflie(seed=seed), seconds)}
    for mode, key in (("lockstep", "snn_deck_sim_lockstep"), ("inproc", "snn_deck_inproc_lockstep")):
        cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
        with DeckInTheLoop.start(cf, mode=mode, weights=weights) as deck:
            result[key] = _hover(cf, seconds, deck.deck_sim.process.pid if deck.deck_sim else None)
    result["deck_weights"] = str(weights) if weights else "deck compiled-in default"
    result["load_average"] = [round(v, 2) for v in os.getloadavg()]
    result["cpus"] = os.cpu_count()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds to time (default 10)")
    parser.add_argument("--deck", action="store_true", help="also time the SNN deck in the loop (JSON)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    if args.deck:
        print(json.dumps(measure_deck(args.seconds), indent=2))
        return 0
    wall, cpu = measure(args.seconds)
    if args.json:
        print(json.dumps({"stock_pid": {"x_realtime_wall": wall, "x_realtime_cpu": cpu}}))
        return 0
    print(f"simulator speed: {wall:.1f} x real time per wall second, {cpu:.1f} x per CPU second")
    print("(stock PID, hover, headless, 1 kHz physics, one thread)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
