"""``groundstation bench train [--json] [--steps N] [--batch B]``: training throughput, ours vs snnTorch.

Forward + backward of the default-size network (``training.train_bench``) in sequence-steps per second, and in
the same run the same network written with snnTorch's ``Synaptic`` neurons; prints both and their ratio.
``--json``: ``{"ours_steps_per_s", "snntorch_steps_per_s", "ratio", "batch", "steps", "threads"}``.
``--threads N`` sets torch's intra-op thread count for both sides. snnTorch is an optional dev dependency:
without it the command says how to install it and measures ours only.
"""

from __future__ import annotations

import argparse
import json
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench", help="benchmarks (training throughput)")
    sub = parser.add_subparsers(title="benchmarks", metavar="BENCH")
    train = sub.add_parser("train", help="forward+backward throughput: ours vs the snnTorch baseline")
    train.add_argument("--json", action="store_true", help="print one JSON object")
    train.add_argument("--steps", type=int, default=500, help="sequence length (default 500)")
    train.add_argument("--batch", type=int, default=32, help="batch size (default 32)")
    train.add_argument("--repeats", type=int, default=2, help="timed runs after the warm-up (best kept)")
    train.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch intra-op threads for both (default: torch's, = cores)",
    )
    train.set_defaults(handler=_train)
    parser.set_defaults(handler=lambda args: (parser.print_help(), 2)[1])


def _train(args: argparse.Namespace) -> int:
    from neurocf_common.errors import UserFacingError
    from training.train_bench import bench_train, snntorch_available

    if (
        args.steps < 1
        or args.batch < 1
        or args.repeats < 1
        or (args.threads is not None and args.threads < 1)
    ):
        raise UserFacingError("bench train: --steps, --batch, --repeats and --threads must be >= 1")
    if not snntorch_available():
        print(
            "snnTorch is not installed, so there is no baseline: pip install snntorch==1.0.0 "
            "(an optional dev dependency); measuring ours only",
            file=sys.stderr,
        )
    result = bench_train(args.steps, args.batch, args.repeats, args.threads)
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    print(f"batch {result.batch}, sequences of {result.steps} steps, forward + backward")
    print(f"threads   {result.threads:10d}")
    print(f"ours      {result.ours_steps_per_s:10.0f} sequence-steps/s")
    if result.snntorch_steps_per_s is not None:
        print(f"snnTorch  {result.snntorch_steps_per_s:10.0f} sequence-steps/s")
        print(f"ratio     {result.ratio:10.2f}x")
    return 0
