"""``groundstation lab fly|fallback``: headless lock-step flights on the simulator, with the deck in the loop.

``lab fly SEQUENCE --controller pid snn --seeds 0 1 2`` flies each controller on each seed and prints one
JSON object: every run's metrics and the medians per controller. ``lab fallback`` measures the patch's
fallback to the PID when the deck falls silent in flight, and its recovery.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from pathlib import Path

from crazyflie_sim.deck.bridge import default_weights
from flightlab.flights import fallback_flight, fly
from neurocf_common.errors import UserFacingError


def register(subparsers: argparse._SubParsersAction) -> None:
    lab = subparsers.add_parser("lab", help="headless flights on the simulator (lock step, deck in the loop)")
    lab_sub = lab.add_subparsers(title="lab commands", metavar="LABCOMMAND")
    fly_parser = lab_sub.add_parser("fly", help="fly a sequence headless with the PID and/or the SNN")
    fly_parser.add_argument("sequence", nargs="?", default="paper-step", help="preset name or YAML file")
    fly_parser.add_argument("--controller", nargs="+", choices=("pid", "snn"), default=["pid", "snn"])
    fly_parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    _add_deck_arguments(fly_parser)
    fly_parser.set_defaults(handler=_fly)
    fallback = lab_sub.add_parser("fallback", help="silence the deck in hover: fallback and recovery")
    fallback.add_argument("--seed", type=int, default=0)
    fallback.add_argument("--silence", type=float, default=2.0, help="seconds of silence (default 2)")
    _add_deck_arguments(fallback)
    fallback.set_defaults(handler=_fallback)


def _add_deck_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--weights",
        default="default",
        help="default (models/default/weights.snnw), compiled (the deck's built-in weights) or a .snnw",
    )
    parser.add_argument(
        "--deck-mode",
        choices=("inproc", "lockstep"),
        default="inproc",
        help="the deck's code in process (default), or deck_sim over its ptys (the same bits)",
    )


def _weights(value: str) -> Path | None:
    if value == "compiled":
        return None
    if value == "default":
        found = default_weights()
        if found is None:
            raise UserFacingError(
                "models/default/weights.snnw does not exist; use --weights compiled or a file"
            )
        return found
    path = Path(value)
    if not path.is_file():
        raise UserFacingError(f"--weights {value}: no such file")
    return path


def _median(values: list) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(finite) if finite else None


def _fly(args: argparse.Namespace) -> int:
    weights = _weights(args.weights)
    runs = [
        fly(controller, args.sequence, seed, weights, args.deck_mode)
        for seed in args.seeds
        for controller in args.controller
    ]
    medians = {}
    for controller in args.controller:
        mine = [r for r in runs if r["controller"] == controller]
        medians[controller] = {
            "rise_s": _median([r["rise_s"] for r in mine]),
            "overshoot_mm": _median([r["overshoot_mm"] for r in mine]),
            "hold_rms_mm": {a: _median([r["hold_rms_mm"][a] for r in mine]) for a in "xyz"},
            "snn_share_airborne": _median([r["snn_share_airborne"] for r in mine]),
            "failed": sum(r["failed"] for r in mine),
        }
    result = {
        "weights": str(weights) if weights else "deck compiled-in default",
        "deck_mode": args.deck_mode,
        "seeds": args.seeds,
        "medians": medians,
        "runs": runs,
    }
    print(json.dumps(result, indent=2))
    return 1 if any(r["failed"] for r in runs) else 0


def _fallback(args: argparse.Namespace) -> int:
    result = fallback_flight(args.seed, _weights(args.weights), args.silence, args.deck_mode)
    print(json.dumps(result, indent=2))
    return 0
