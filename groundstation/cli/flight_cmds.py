"""``groundstation scan``, ``fly`` and ``report``: finding Crazyflies, flight tests and their results."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from groundstation.cli.outputs import require_writable_dir
from groundstation.cli.signals import cancel_on_signals
from groundstation.crazyflie.link import DEFAULT_TIMEOUT_S, connect, scan
from groundstation.flight.controller import CONTROLLER_PARAM
from groundstation.flight.fly import FlyOptions, fly_runs
from groundstation.flight.report import format_text, plot, report
from groundstation.flight.runs import load_traces, write_text_atomic
from groundstation.flight.safety import check_sequence
from groundstation.flight.sequence import CONTROLLERS, POSITION_SOURCES, load_sequence, sequence_names
from groundstation.telemetry.log_config import load_preset
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError


def register(subparsers: argparse._SubParsersAction) -> None:
    scan_parser = subparsers.add_parser(
        "scan", help="list the Crazyflies the radio, USB and UDP drivers can see"
    )
    scan_parser.add_argument("--json", action="store_true", help="print {uris, notes} as JSON")
    scan_parser.add_argument(
        "--sim", action="store_true", help="also list the in-process simulator (sim://0)"
    )
    scan_parser.set_defaults(handler=_scan)

    fly = subparsers.add_parser("fly", help="fly a flight-test sequence and record every run")
    fly.add_argument("sequence", help=f"a preset ({', '.join(sequence_names())}) or a sequence YAML file")
    fly.add_argument(
        "--uri", required=True, help="cflib URI: radio://0/80/2M, usb://0, udp://127.0.0.1:19850, sim://0"
    )
    fly.add_argument("--controller", choices=CONTROLLERS, required=True, help="which rate controller flies")
    fly.add_argument("--runs", type=int, default=None, help="repetitions (default: the sequence's)")
    fly.add_argument(
        "--out", type=Path, default=None, help="directory for run_NNN.csv/.json, summary.json, report.png"
    )
    fly.add_argument("--json", action="store_true", help="print the summary as JSON")
    fly.add_argument(
        "--position-source", choices=POSITION_SOURCES, default=None, help="override the sequence's"
    )
    fly.add_argument(
        "--replay", type=Path, default=None, help="positions to replay (source csv): time_s,x,y,z"
    )
    fly.add_argument(
        "--mocap", nargs=3, metavar=("SYSTEM", "HOST", "BODY"), help="motion capture (source mocap)"
    )
    fly.add_argument(
        "--controller-param", default=CONTROLLER_PARAM, help="parameter that selects the controller"
    )
    fly.add_argument("--log-config", default="flight", help="log configuration preset or YAML file")
    fly.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds to wait for the link")
    fly.set_defaults(handler=_fly)

    rep = subparsers.add_parser("report", help="metrics and plots of recorded runs (or the authors' CSVs)")
    rep.add_argument("paths", nargs="+", type=Path, metavar="CSV_OR_RUN_DIR")
    rep.add_argument("--json", action="store_true", help="print the summary as JSON")
    rep.add_argument(
        "--plot", type=Path, default=None, metavar="FILE.png", help="write the paper-style figure"
    )
    rep.add_argument(
        "--position",
        choices=("mocap", "onboard", "kalman"),
        default="mocap",
        help="which position of the authors' CSVs to measure (run CSVs always use x, y, z)",
    )
    rep.set_defaults(handler=_report)


def _scan(args: argparse.Namespace) -> int:
    result = scan(include_simulator=args.sim)
    if args.json:
        print(json.dumps({"uris": result.uris, "notes": result.notes}, indent=2))
    else:
        for uri in result.uris:
            print(uri)
        if not result.uris:
            print("no Crazyflie found")
        for note in result.notes:
            print(f"note: {note}", file=sys.stderr)
    return 0


def _fly(args: argparse.Namespace) -> int:
    sequence = load_sequence(args.sequence)  # checked in full at load: nothing connects for a bad plan
    if args.position_source:
        from dataclasses import replace

        sequence = replace(sequence, position_source=args.position_source)
    check_sequence(sequence)
    runs = args.runs if args.runs is not None else sequence.repetitions
    if runs < 1:
        raise UserFacingError("--runs must be at least 1")
    load_preset(args.log_config)  # a bad log configuration is refused before connecting too
    if args.out is not None:
        require_writable_dir(args.out, "--out")
    options = FlyOptions(
        controller=args.controller,
        runs=runs,
        out_dir=args.out,
        controller_param=args.controller_param,
        log_preset=args.log_config,
        replay=args.replay,
        mocap=tuple(args.mocap) if args.mocap else None,
    )
    cancel, cut = CancelToken(), CancelToken()
    with cancel_on_signals(
        cancel,
        "landing, then writing what was flown (again to cut the motors at any height)",
        again=cut,
        again_message="cutting the motors",
    ):
        with connect(args.uri, args.timeout) as link:
            traces, notes = fly_runs(
                link, sequence, options, _print_progress, cancel, cut, simulator=args.simulator
            )
    for note in notes:
        print(note, file=sys.stderr)
    try:
        result = report(traces)
    except UserFacingError as exc:
        result = {"runs": len(traces), "failed": sum(t.failed for t in traces), "axes": {}, "note": str(exc)}
    if args.out is not None:
        try:
            write_text_atomic(args.out / "summary.json", json.dumps(result, indent=2) + "\n")
            if result.get("axes") and any(not t.failed for t in traces):
                plot(traces, args.out / "report.png")
        except OSError as exc:
            print(
                f"error: could not write the summary to {args.out} ({exc.strerror or exc}); the runs are"
                " in the files listed above",
                file=sys.stderr,
            )
            result["failed"] = result.get("failed") or len(traces)
    print(
        json.dumps(result, indent=2)
        if args.json
        else format_text(result)
        if result.get("axes")
        else result["note"]
    )
    if cancel.cancelled and not traces:
        return 130
    return 1 if result["failed"] else 0


def _print_progress(event) -> None:
    print(f"{event.task}: {event.message}", file=sys.stderr)


def _report(args: argparse.Namespace) -> int:
    traces = load_traces(args.paths, args.position)
    result = report(traces)
    if args.plot is not None:
        plot(traces, args.plot)
    print(json.dumps(result, indent=2) if args.json else format_text(result))
    return 0
