"""The lab's flights: a sequence flown with the stock PID or the SNN on the simulated deck, and the
deck's fallback in flight.

``fly(controller, sequence, seed, weights, deck_mode)`` flies one run of a YAML sequence (a preset such as
``paper-step``, or a file) on the paper's airframe (the 35 g Crazyflie with its Teensy deck, for both
controllers, so a comparison differs only in the controller) in a motion-capture room (headless.py) and
returns the run's metrics (groundstation/flight/metrics.py) with the facts of the flight: the SNN's share
of the airborne samples, where it landed and the patch's link counters.

``fallback_flight`` hovers on the SNN, silences the deck (its TX line), counts the periods until
``snn_link.active`` is 0 while hovering on the PID, then lets the deck speak again and counts the periods
until the SNN drives again (``recoverN`` good replies).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crazyflie_sim.deck.bridge import DeckInTheLoop, Fault, WireTiming
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from flightlab.headless import LockstepClock, MocapModel, fly_sequence, snn_share_airborne
from groundstation.flight.metrics import run_metrics
from groundstation.flight.sequence import load_sequence
from neurocf_common.errors import UserFacingError

TICKS_PER_PERIOD = 2  # the patch's rate loop exchanges with the deck every 2 ms


def _mm(value: float | None) -> float | None:
    return None if value is None else value * 1000.0


def fly(
    controller: str,
    sequence: str = "paper-step",
    seed: int = 0,
    weights: Path | None = None,
    deck_mode: str = "inproc",
    timing: WireTiming | None = None,
    mocap: MocapModel | None = None,
) -> dict:
    """One run of ``sequence`` with ``controller`` ("pid" or "snn"); its metrics and flight facts.

    ``weights``: the blob the deck flies (None: its compiled-in default). ``deck_mode``: "inproc" (the
    deck's code in this process) or "lockstep" (``deck_sim`` over its ptys; the same bits)."""
    seq = load_sequence(sequence)
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
    deck = DeckInTheLoop.start(cf, deck_mode, weights, timing) if controller == "snn" else None
    try:
        trace = fly_sequence(cf, seq, controller, seed, mocap or MocapModel())
        counters = cf.patch.link.counters()
    finally:
        if deck is not None:
            deck.close()
    metrics = run_metrics(trace)
    x = metrics["x"]
    return {
        "controller": controller,
        "sequence": seq.name,
        "seed": seed,
        "failed": trace.failed,
        "failure": trace.failure,
        "rise_s": x.rise_s,
        "overshoot_mm": _mm(x.overshoot_m),
        "settling_s": x.settling_s,
        "hold_rms_mm": {axis: _mm(m.rms_hold_m) for axis, m in metrics.items()},
        "snn_share_airborne": snn_share_airborne(trace) or 0.0,
        "landed_at": [float(v) for v in cf.true_state().position],
        "link": counters,
    }


def fallback_flight(
    seed: int = 0, weights: Path | None = None, silence_s: float = 2.0, deck_mode: str = "inproc"
) -> dict:
    """Hover on the SNN, silence the deck, measure the fallback; let it speak, measure the recovery."""
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=seed)
    with DeckInTheLoop.start(cf, deck_mode, weights) as deck:
        clock = LockstepClock(cf, MocapModel(), seed)
        clock.sleep(0.5)
        cf.variables.find_param("snn_ctl.enable").set(1)
        if cf.hl_takeoff(1.0, 2.0) != 0:
            raise UserFacingError("the simulated Crazyflie refused the take-off")
        clock.sleep(5.0)
        if cf.patch.active_mask != 3:
            raise UserFacingError("the SNN is not driving roll and pitch in hover; nothing to fall back from")
        while cf.tick % TICKS_PER_PERIOD:  # start the fault at a period boundary, so periods count exactly
            clock.sleep(0.001)
        t_fault = cf.time_s
        before = np.asarray(cf.true_state().position)
        deck.port.fault = Fault.SILENCE
        periods_to_fallback = _periods_until(clock, lambda: cf.patch.active_mask == 0, 50)
        t_fallback = cf.time_s - TICKS_PER_PERIOD / 1000  # the period that applied the PID
        last_reply_us = cf.patch.last_reply_us  # the deck's last reply (to the request before t_fault)
        deviations = []
        for _ in range(int(round(silence_s * 100))):
            clock.sleep(0.01)
            deviations.append(np.asarray(cf.true_state().position) - before)
        deck.port.fault = Fault.NONE
        periods_to_recover = _periods_until(clock, lambda: cf.patch.active_mask == 3, 200)
        clock.sleep(1.0)
        state = cf.true_state()
        counters = cf.patch.link.counters()
    during = np.asarray(deviations)
    found = periods_to_fallback is not None
    return {
        "periods_to_fallback": periods_to_fallback,
        "ms_silence_to_fallback": round((t_fallback - t_fault) * 1000, 3) if found else None,
        "ms_last_reply_to_fallback": round(t_fallback * 1000 - last_reply_us / 1000, 3) if found else None,
        "max_z_deviation_mm_while_silent": float(np.abs(during[:, 2]).max() * 1000),
        "max_xy_deviation_mm_while_silent": float(np.hypot(during[:, 0], during[:, 1]).max() * 1000),
        "periods_to_recover": periods_to_recover,
        "recover_n": cf.patch.params.recover_n,
        "still_flying": bool(state.position[2] > 0.8 and not state.on_ground),
        "link": counters,
    }


def _periods_until(clock, condition, limit: int) -> int | None:
    for n in range(1, limit + 1):
        clock.sleep(TICKS_PER_PERIOD / 1000)
        if condition():
            return n
    return None
