"""``groundstation record --uri URI --out DIR --preset monitoring|training [--duration S]``: record a
dataset from a live Crazyflie (docs/recording.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groundstation.cli.signals import cancel_on_signals
from groundstation.crazyflie.link import connect
from groundstation.record.recorder import LINK_LOST, PRESETS, Recorder, record_until
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "record", help="record a dataset from a live Crazyflie (500 Hz stream or log blocks)"
    )
    parser.add_argument(
        "--uri", required=True, help="the Crazyflie, e.g. radio://0/80/2M/E7E7E7E7E7 or sim://0"
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="the dataset directory to create"
    )
    parser.add_argument(
        "--preset",
        choices=PRESETS,
        required=True,
        help="training: the patch's 500 Hz app-channel stream; monitoring: cflib log blocks",
    )
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: Ctrl-C)")
    parser.add_argument(
        "--log-config", default="rates", help="monitoring: log preset name or YAML file (default: rates)"
    )
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the link (10)")
    parser.set_defaults(handler=_record)


def _record(args: argparse.Namespace) -> int:
    if args.duration is not None and not args.duration > 0:
        raise UserFacingError(f"--duration must be positive, not {args.duration:g}")
    if args.out.exists() and (not args.out.is_dir() or any(args.out.iterdir())):
        raise UserFacingError(f"{args.out}: already exists and is not an empty directory; not overwriting")
    link = connect(args.uri, timeout_s=args.timeout)
    try:
        recorder = Recorder(link, args.out, args.preset, args.log_config)
        try:
            recorder.start()
        except BaseException:
            if recorder.writer is not None:  # keep what exists, closed and marked
                recorder.stop("error")
            raise
        print(
            f"recording {args.preset} from {args.uri} into {args.out} (Ctrl-C, SIGTERM or SIGHUP stops)",
            file=sys.stderr,
        )

        reported_errors = set()

        def show(status, elapsed_s: float) -> None:
            bad = f"  {status.bad_packets} bad packets" if status.bad_packets else ""
            print(
                f"  {elapsed_s:6.1f} s  {status.samples} samples  {status.lost_samples} lost  "
                f"{status.gaps} gaps{bad}",
                file=sys.stderr,
            )
            for error in set(status.errors) - reported_errors:
                print(f"  warning: {error}", file=sys.stderr)
                reported_errors.add(error)

        stop = CancelToken()
        with cancel_on_signals(stop, "stopping; the dataset keeps what was recorded"):
            try:  # the token's wait() is what record_until polls between pumps
                reason = record_until(recorder, args.duration, on_status=show, stop=stop)
            except KeyboardInterrupt:  # a Ctrl-C that came before the handler was in place
                reason = "stopped"
            except UserFacingError:
                if recorder.writer is not None and recorder.writer.failed is not None:
                    recorder.stop(
                        "write failed"
                    )  # the stream off; the dataset keeps its whole chunks, unclosed
                raise
        recorder.stop(reason)
        status = recorder.status()
    finally:
        link.close()
    summary = f"{status.samples} samples, {status.lost_samples} lost, {status.gaps} gaps"
    if reason == LINK_LOST:
        print(
            f"error: the link to {args.uri} was lost ({status.link_lost}); {args.out} is closed and holds "
            f"everything received ({summary}), marked as ended by link loss",
            file=sys.stderr,
        )
        return 1
    print(f"recorded {args.out}: {summary}")
    return 0
