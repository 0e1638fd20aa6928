"""``groundstation evaluate``: a model run open loop on logged flights, scored against the logged PID."""

from __future__ import annotations

import argparse
import json
import sys

from training.evaluation import evaluate, format_table
from training.models import resolve_model


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="score a model against the logged PID terms of real flights",
        description="Runs MODEL open loop on each log (setpoints and gyro in) and scores its P, I, D, "
        "control-band D and sum against the logged pid_rate terms. Samples counted: from 2 s after "
        "lift-off to 0.5 s before touchdown or a crash (docs/evaluation.md).",
    )
    parser.add_argument(
        "--model", required=True, help="model directory, .snnw blob, 'pid[:gains]' or 'tinysnn:PATH'"
    )
    parser.add_argument(
        "--data", nargs="+", required=True, metavar="LOG", help="µSD logs or dataset directories"
    )
    parser.add_argument(
        "--max-lag", type=int, default=50, help="largest lag searched, in samples (default 50)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    model = resolve_model(args.model)
    report = evaluate(
        model, args.data, max_lag=args.max_lag, warn=lambda m: print(f"warning: {m}", file=sys.stderr)
    )
    if report.samples == 0:
        print("error: no flight had a scored stretch of at least 5 s", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report.as_json(), indent=2))
    else:
        print(format_table(report))
    return 0
