"""Data commands: ``import-usd``, ``dataset info|verify|repair|synth|windows`` and ``pid-check``.

Commands over many files report each bad file on stderr, carry on with the others, and exit 1 if any
failed (2 is left to the top level for a single bad input).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from neurocf_common.atomic import check_output_dir
from neurocf_common.errors import UserFacingError
from neurocf_common.files import check_input_file
from training.data.agreement import flight_agreement, format_table
from training.data.dataset import loss_of, open_dataset, repair_dataset, verify_dataset
from training.data.flight import load_flight
from training.data.importer import import_usdlog
from training.data.segments import flight_window
from training.data.synthetic import (
    KINDS,
    MAX_DURATION_S,
    MAX_FLIGHTS,
    check_duration,
    dataset_bytes,
    write_synthetic_dataset,
)
from training.data.usdlog import MAX_USDLOG_BYTES


def register(subparsers: argparse._SubParsersAction) -> None:
    imp = subparsers.add_parser("import-usd", help="convert µSD-card logs into datasets (one per log)")
    imp.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    imp.add_argument("--out", required=True, type=Path, help="directory that receives one dataset per log")
    imp.add_argument("--no-strict", action="store_true", help="import a log whose CRC fails (with a warning)")
    imp.set_defaults(handler=_import_usd)

    check = subparsers.add_parser("pid-check", help="recompute the rate PID from logs and compare with it")
    check.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    check.add_argument("--json", action="store_true")
    check.add_argument("--naive", action="store_true", help="no reset detection and no re-sync after gaps")
    check.set_defaults(handler=_pid_check)

    dataset = subparsers.add_parser("dataset", help="inspect, repair or synthesise datasets")
    sub = dataset.add_subparsers(title="dataset commands", metavar="ACTION")
    info = sub.add_parser("info", help="summary of a dataset directory")
    info.add_argument("path", type=Path, metavar="PATH")
    info.add_argument("--json", action="store_true")
    info.add_argument("--recover", action="store_true", help="show an unclosed or damaged dataset anyway")
    info.set_defaults(handler=_info)
    verify = sub.add_parser(
        "verify", help="check every chunk, the recorded digest and counts; flag data a repair lost"
    )
    verify.add_argument("paths", nargs="+", type=Path, metavar="PATH")
    verify.add_argument("--json", action="store_true")
    verify.set_defaults(handler=_verify)
    repair = sub.add_parser(
        "repair",
        help="close an interrupted recording at its last whole chunk (says what is lost; a loss of "
        "recorded data needs --accept-loss)",
    )
    repair.add_argument("path", type=Path, metavar="PATH")
    repair.add_argument("--json", action="store_true")
    repair.add_argument(
        "--accept-loss",
        action="store_true",
        help="close it even though recorded samples are lost (the original manifest and the dropped "
        "bytes are kept beside it)",
    )
    repair.set_defaults(handler=_repair)
    synth = sub.add_parser("synth", help="write synthetic 500 Hz training flights")
    synth.add_argument("--out", required=True, type=Path)
    synth.add_argument("--seed", type=int, default=0)
    synth.add_argument("--flights", type=int, default=8, help=f"number of flights (1..{MAX_FLIGHTS})")
    synth.add_argument(
        "--duration",
        type=float,
        default=20.0,
        help=f"seconds per flight (over 1, at most {MAX_DURATION_S:g})",
    )
    synth.add_argument("--kind", choices=KINDS, default="mixed")
    synth.set_defaults(handler=_synth)
    windows = sub.add_parser("windows", help="lift-off and scoring window of flights (logs or datasets)")
    windows.add_argument("paths", nargs="+", type=Path, metavar="PATH")
    windows.add_argument("--json", action="store_true")
    windows.set_defaults(handler=_windows)
    dataset.set_defaults(handler=lambda _args: dataset.print_help() or 0)


def _each(paths: list[Path], work: Callable[[Path], object]) -> tuple[list[object], int]:
    """Run ``work`` per path; print its warnings and errors on stderr; -> (results, failures)."""
    results, failures = [], 0
    for path in paths:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                results.append(work(path))
            except UserFacingError as exc:
                print(f"error: {exc}", file=sys.stderr)
                failures += 1
        for warning in caught:
            print(f"warning: {warning.message}", file=sys.stderr)
    return results, failures


def _import_usd(args: argparse.Namespace) -> int:
    sizes = []
    for log in args.logs:  # fail fast: unreadable logs and an unwritable --out before any work
        try:
            sizes.append(check_input_file(log, "a µSD log", MAX_USDLOG_BYTES).st_size)
        except UserFacingError:
            pass  # reported with the others below
    check_output_dir(args.out, "the imported datasets", need_bytes=sum(sizes))

    def work(log: Path):
        target = args.out / (f"{log.parent.name}-{log.name}" if log.parent.name else log.name)
        dataset = import_usdlog(log, target, strict=not args.no_strict)
        print(f"{log} -> {target} ({dataset.n_samples} samples, {dataset.rate_hz:.1f} Hz)")
        return dataset

    _, failures = _each(args.logs, work)
    if failures:
        print(f"{failures} of {len(args.logs)} logs failed", file=sys.stderr)
    return 1 if failures else 0


def _pid_check(args: argparse.Namespace) -> int:
    tables, failures = _each(args.logs, lambda p: flight_agreement(load_flight(p), resync=not args.naive))
    rows = [row for table in tables for row in table]
    if args.json:
        print(json.dumps([r.to_json() for r in rows], indent=2))
    elif rows:
        print(format_table(rows))
    return 1 if failures else 0


def _info(args: argparse.Namespace) -> int:
    summary = open_dataset(args.path, recover=args.recover).summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{summary['path']}: {summary['name']}")
    print(f"  source     {summary['source']['kind']} {[f.get('name') for f in summary['source']['files']]}")
    duration, rate = summary["duration_s"], summary["rate_hz"]
    print(f"  samples    {summary['n_samples']} over {duration:.2f} s at {rate:.1f} Hz")
    print(
        f"  synchronous {summary['synchronous']}, complete {summary['complete']}, gaps {len(summary['gaps'])}"
    )
    print(f"  channels   {', '.join(c['name'] for c in summary['channels'])}")
    for problem in summary["problems"]:
        print(f"  problem    {problem}")
    if summary["loss"]:
        print(f"  LOSS       {summary['loss']}")
    if summary["notes"]:
        print(f"  notes      {summary['notes']}")
    return 0


def _verify(args: argparse.Namespace) -> int:
    results = []
    for path in args.paths:
        dataset, problems = verify_dataset(path)
        results.append({"path": str(path), "verified": not problems, "problems": problems})
        if args.json:
            continue
        if problems:
            for problem in problems:
                print(f"FAILED {problem}", file=sys.stderr)
        else:
            duration = dataset.summary()["duration_s"]
            print(f"verified {path}: {dataset.n_samples} samples ({duration:.2f} s), digest and counts match")
    if args.json:
        print(json.dumps(results, indent=2))
    return 0 if all(r["verified"] for r in results) else 1


def _repair(args: argparse.Namespace) -> int:
    report = repair_dataset(args.path, accept_loss=args.accept_loss)
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
        return 1 if not report.applied else 0
    if not report.applied:
        print(
            f"error: {report.path}: {report.problem}; closing it would lose {report.loss_text()} that the "
            f"manifest recorded. Nothing was changed: run `groundstation dataset repair {report.path} "
            "--accept-loss` to close it at its last whole chunk (the original manifest and the dropped "
            "bytes are kept beside it)",
            file=sys.stderr,
        )
        return 1
    if not report.changed:
        verdict = loss_of(open_dataset(report.path).manifest)
        print(
            f"{report.path}: complete and verified; nothing to repair" + (f" ({verdict})" if verdict else "")
        )
        return 0
    print(f"{report.path}: closed with {report.samples_kept} samples in {report.chunks_kept} chunks")
    if report.lost_samples or report.lost_chunks or report.content_changed:
        print(f"  LOST {report.loss_text()} ({report.problem}); accepted with --accept-loss")
    if report.dropped_bytes:
        torn = f", a torn last chunk of {report.torn_samples} samples" if report.torn_samples else ""
        print(
            f"  dropped {report.dropped_bytes} bytes{torn} ({report.problem}); kept in {report.dropped_file}"
        )
    print(f"  the manifest as it was is kept in {report.original_manifest}")
    return 0


def _synth(args: argparse.Namespace) -> int:
    if not 1 <= args.flights <= MAX_FLIGHTS:
        raise UserFacingError(
            f"dataset synth: --flights must be between 1 and {MAX_FLIGHTS}, not {args.flights}"
        )
    try:
        duration = check_duration(args.duration)
    except UserFacingError as exc:
        raise UserFacingError(f"dataset synth: --duration: {exc}") from None
    check_output_dir(args.out, "the synthetic flights", need_bytes=args.flights * dataset_bytes(duration))
    for path in write_synthetic_dataset(args.out, args.seed, args.flights, duration, args.kind):
        print(path)
    return 0


def _windows(args: argparse.Namespace) -> int:
    def work(path: Path):
        flight = load_flight(path)
        return flight.name, flight.n_samples, flight_window(flight)

    results, failures = _each(args.paths, work)
    if args.json:
        print(json.dumps([{"name": n, "n_samples": t, **w.to_json()} for n, t, w in results], indent=2))
    else:
        for name, n_samples, w in results:
            status = f"skipped: {w.skipped_reason}" if w.skipped_reason else f"{w.n_scored} scored"
            print(
                f"{name}: {n_samples} samples, lift-off {w.run_start}, "
                f"score [{w.score_start}, {w.score_stop}) stopped by {w.stop_cause}; {status}"
            )
    return 1 if failures else 0
