"""Headless lock-step flights with the SNN deck in the loop: the paper's position step and a fallback.

``python -m groundstation.sim.snn_deck.flights [--seeds 0 1 2] [--weights FILE|default|compiled]``
prints one JSON object: the position step flown with the stock rate PID and with the SNN on ``deck_sim``,
each with rise time, overshoot and hold RMS as ``groundstation.flight.metrics`` defines them (pinned on
the authors' real position tests), and the fallback flight.

The position step (the paper's test): boot 0.5 s, take off to 1.0 m in 2 s, hold 3 s, go to
(0.5, 0, 1.0) in 2 s, hold 8 s, back to (0, 0, 1.0) in 2 s, hold 2 s, land in 2 s, motion capture as
extpos at 100 Hz with 0.2 mm noise, the paper's 35 g airframe. With the SNN, ``snn_ctl.enable`` is set
before take-off, so the SNN flies roll and pitch from the moment the motors spin (after ``recoverN``
good replies); yaw stays on the PID (the patch's default).

The fallback flight: hover on the SNN, silence the deck (its TX line), count the periods until
``snn_link.active`` is 0 and keep hovering on the PID; then let the deck speak again and count the
periods until the SNN drives again (``recoverN`` good replies).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groundstation.flight.metrics import run_metrics
from groundstation.flight.trace import Command, FlightTrace
from groundstation.sim.firmware.config import SimConfig
from groundstation.sim.firmware.crazyflie import SimCrazyflie
from groundstation.sim.snn_deck.bridge import DeckInTheLoop, Fault, WireTiming, default_weights
from neurocf_common.errors import UserFacingError

MOCAP_HZ = 100
MOCAP_NOISE_M = 0.0002
TICKS_PER_PERIOD = 2


@dataclass
class Recorder:
    """Steps a SimCrazyflie with motion-capture extpos at 100 Hz and records what the metrics need."""

    cf: SimCrazyflie
    seed: int
    rows: list[tuple[float, ...]] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed + 1000)

    def run(self, seconds: float) -> None:
        cf = self.cf
        patch = cf.patch
        every = 1000 // MOCAP_HZ
        for _ in range(int(round(seconds * 1000))):
            cf.step()
            if cf.tick % every == 0:
                s = cf.true_state()
                noise = self.rng.normal(0.0, MOCAP_NOISE_M, 3)
                cf.extpos(s.position[0] + noise[0], s.position[1] + noise[1], s.position[2] + noise[2])
                sp = cf.active_setpoint
                active = patch.active_mask if patch is not None else 0
                self.rows.append((cf.time_s, *s.position, sp.x, sp.y, sp.z, active))

    def command(self, kind: str, target: tuple[float, float, float] | None, duration: float, **kw) -> None:
        self.commands.append(Command(self.cf.time_s, kind, target, duration, kw.get("measure", False)))

    def trace(self, controller: str) -> FlightTrace:
        a = np.asarray(self.rows)
        names = ("x", "y", "z", "target_x", "target_y", "target_z", "snn_active")
        return FlightTrace(a[:, 0], {n: a[:, k + 1] for k, n in enumerate(names)}, self.commands, controller)


def _expect_ok(code: int, what: str) -> None:
    if code != 0:
        raise UserFacingError(f"the simulated Crazyflie refused {what} (code {code})")


def position_step(
    controller: str,
    seed: int = 0,
    weights: Path | None = None,
    timing: WireTiming | None = None,
    mode: str = "lockstep",
) -> dict:
    """Fly the paper's position step with ``controller`` "pid" or "snn" (``mode``: "lockstep" for
    deck_sim, "inproc" for the same bits in this process); metrics and flight facts."""
    if controller not in ("pid", "snn"):
        raise UserFacingError(f"controller must be 'pid' or 'snn', not {controller!r}")
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
    deck = DeckInTheLoop.start(cf, mode, weights, timing) if controller == "snn" else None
    try:
        rec = Recorder(cf, seed)
        rec.run(0.5)
        if deck is not None:
            cf.variables.find_param("snn_ctl.enable").set(1)
        rec.command("takeoff", (0.0, 0.0, 1.0), 2.0)
        _expect_ok(cf.hl_takeoff(1.0, 2.0), "take-off")
        rec.run(5.0)
        rec.command("go_to", (0.5, 0.0, 1.0), 2.0, measure=True)
        _expect_ok(cf.hl_go_to(0.5, 0.0, 1.0, 0.0, 2.0), "go_to")
        rec.run(10.0)
        rec.command("go_to", (0.0, 0.0, 1.0), 2.0)
        _expect_ok(cf.hl_go_to(0.0, 0.0, 1.0, 0.0, 2.0), "go_to back")
        rec.run(4.0)
        rec.command("land", (0.0, 0.0, 0.0), 2.0)
        _expect_ok(cf.hl_land(0.0, 2.0), "land")
        rec.run(4.0)
        counters = cf.patch.link.counters()
    finally:
        if deck is not None:
            deck.close()
    trace = rec.trace(controller)
    metrics = run_metrics(trace)
    airborne = trace.column("z") > 0.05
    active = trace.column("snn_active")
    return {
        "controller": controller,
        "seed": seed,
        "rise_s": metrics["x"].rise_s,
        "overshoot_mm": None if metrics["x"].overshoot_m is None else metrics["x"].overshoot_m * 1000,
        "hold_rms_mm": {a: None if m.rms_hold_m is None else m.rms_hold_m * 1000 for a, m in metrics.items()},
        "snn_share_airborne": float(np.mean(active[airborne] == 3)) if airborne.any() else 0.0,
        "landed_at": [float(v) for v in trace.columns["x"][-1:]] + [float(trace.columns["z"][-1])],
        "link": counters,
    }


def fallback_flight(
    seed: int = 0, weights: Path | None = None, silence_s: float = 2.0, mode: str = "lockstep"
) -> dict:
    """Hover on the SNN, silence the deck, measure the fallback; let it speak, measure the recovery."""
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
    with DeckInTheLoop.start(cf, mode, weights) as deck:
        rec = Recorder(cf, seed)
        rec.run(0.5)
        cf.variables.find_param("snn_ctl.enable").set(1)
        _expect_ok(cf.hl_takeoff(1.0, 2.0), "take-off")
        rec.run(5.0)
        if cf.patch.active_mask != 3:
            raise UserFacingError("the SNN is not driving roll and pitch in hover; nothing to fall back from")
        while cf.tick % TICKS_PER_PERIOD:  # start the fault at a period boundary, so periods count exactly
            rec.run(0.001)
        t_fault = cf.time_s
        before = cf.true_state().position
        deck.port.fault = Fault.SILENCE
        periods_to_fallback = _periods_until(rec, lambda: cf.patch.active_mask == 0, 50)
        t_fallback = cf.time_s - TICKS_PER_PERIOD / 1000  # the period that applied the PID
        last_reply_us = cf.patch.last_reply_us  # the deck's last reply (to the request before t_fault)
        rec.run(silence_s)
        during = np.asarray([r for r in rec.rows if r[0] > t_fault])
        deck.port.fault = Fault.NONE
        periods_to_recover = _periods_until(rec, lambda: cf.patch.active_mask == 3, 200)
        rec.run(1.0)
        state = cf.true_state()
        counters = cf.patch.link.counters()
    z_dev = np.abs(during[:, 3] - before[2])
    xy_dev = np.hypot(during[:, 1] - before[0], during[:, 2] - before[1])
    found = periods_to_fallback is not None
    return {
        "periods_to_fallback": periods_to_fallback,
        "ms_silence_to_fallback": round((t_fallback - t_fault) * 1000, 3) if found else None,
        "ms_last_reply_to_fallback": round(t_fallback * 1000 - last_reply_us / 1000, 3) if found else None,
        "max_z_deviation_mm_while_silent": float(z_dev.max() * 1000),
        "max_xy_deviation_mm_while_silent": float(xy_dev.max() * 1000),
        "periods_to_recover": periods_to_recover,
        "recover_n": cf.patch.params.recover_n,
        "still_flying": bool(state.position[2] > 0.8 and not state.on_ground),
        "link": counters,
    }


def _periods_until(rec: Recorder, condition, limit: int) -> int | None:
    for n in range(1, limit + 1):
        rec.run(TICKS_PER_PERIOD / 1000)
        if condition():
            return n
    return None


def _weights_arg(value: str) -> Path | None:
    if value == "compiled":
        return None
    if value == "default":
        found = default_weights()
        if found is None:
            raise UserFacingError(
                "models/default/weights.snnw does not exist; use --weights compiled or a file"
            )
        return found
    return Path(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument(
        "--weights",
        default="default" if default_weights() else "compiled",
        help="default (models/default/weights.snnw), compiled (the deck's built-in weights) or a .snnw",
    )
    parser.add_argument(
        "--mode", choices=("lockstep", "inproc"), default="lockstep", help="deck_sim, or its code in-process"
    )
    args = parser.parse_args(argv)
    try:
        weights = _weights_arg(args.weights)
        result = {
            "weights": str(weights) if weights else "deck compiled-in default",
            "mode": args.mode,
            "runs": [],
        }
        for seed in args.seeds:
            for controller in ("pid", "snn"):
                result["runs"].append(position_step(controller, seed, weights, mode=args.mode))
        result["fallback"] = fallback_flight(args.seeds[0], weights, mode=args.mode)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        json.dumps(result, indent=2, default=lambda v: None if isinstance(v, float) and math.isnan(v) else v)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
