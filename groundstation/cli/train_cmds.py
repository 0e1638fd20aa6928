"""``groundstation train``: BPTT training of the spiking rate controller on 500 Hz flight data.

    groundstation train --data PATH... --out MODEL_DIR [--config FILE] [--axis roll|pitch|yaw|all]
                        [--epochs N] [--preset NAME] [--show-params] [--force]

Progress goes to stderr as plain text (epoch, loss, ETA); the summary to stdout. Ctrl-C, SIGTERM or
SIGHUP stops training cleanly and still writes the best model found so far.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TextIO

from groundstation.cli.outputs import require_writable_dir
from groundstation.cli.signals import cancel_on_signals
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressEvent, format_duration
from training.config import PRESETS, resolve_config
from training.snn.param_table import format_parameter_table
from training.snn.params import AXES


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("train", help="train the spiking rate controller on flight data (BPTT)")
    parser.add_argument(
        "--data", nargs="+", metavar="PATH", help="flights: dataset dirs, usdlog files, or dirs of them"
    )
    parser.add_argument("--out", metavar="MODEL_DIR", help="model directory to write")
    parser.add_argument("--config", metavar="FILE", help="YAML training config (see docs/training.md)")
    parser.add_argument("--preset", choices=sorted(PRESETS), help="named config to start from")
    parser.add_argument("--axis", choices=("roll", "pitch", "yaw", "all"), help="axes to train (default all)")
    parser.add_argument("--epochs", type=int, metavar="N", help="maximum number of epochs")
    parser.add_argument("--name", help="model name stored in model.json (default: the directory name)")
    parser.add_argument("--force", action="store_true", help="replace an existing model in MODEL_DIR")
    parser.add_argument("--show-params", action="store_true", help="print the parameter table and exit")
    parser.set_defaults(handler=_run)


class TextProgress:
    """Progress events as plain text: one rewritten line on a terminal, one line per epoch otherwise."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.live = stream.isatty()

    def __call__(self, event: ProgressEvent) -> None:
        data = event.data
        if event.kind == "progress" and "val_loss" not in data:
            if self.live:
                line = (
                    f"\repoch {data['epoch']} step {data['step']}/{data['steps']} loss {data['loss']:.4f} "
                    f"ETA {format_duration(data.get('eta_s'))}"
                )
                self.stream.write(line.ljust(72))
                self.stream.flush()
            return
        if event.kind == "progress":
            eta = format_duration(data.get("eta_s"))
            text = f"{event.message}  [{100 * (event.fraction or 0):3.0f} %, ETA {eta}]"
        else:
            text = f"{event.kind}: {event.message}"
        self.stream.write(("\r" if self.live else "") + text.ljust(72 if self.live else 0) + "\n")
        self.stream.flush()


def _rescue(result, config, data, args, out: Path, exc: OSError) -> Path:
    """The trained model when ``out`` could not take it (a full or read-only disk): saved under the
    temporary directory instead, and said where; if that fails too, one line says so."""
    import tempfile

    from training.train import save_model

    rescue = Path(tempfile.mkdtemp(prefix=f"neuro-crazyflie-model-{out.name}-"))
    reason = exc.strerror or str(exc)
    try:
        save_model(rescue, result, config, data, name=args.name or out.name, overwrite=True)
    except OSError as again:
        raise UserFacingError(
            f"cannot write the model to {out} ({reason}) nor to {rescue} ({again.strerror or again});"
            " free some space and train again"
        ) from again
    print(f"error: cannot write the model to {out} ({reason}); saved it in {rescue}", file=sys.stderr)
    return rescue


def _run(args: argparse.Namespace) -> int:
    from training.train import build_model, load_training_data, save_model, train

    overrides = {}
    if args.axis:
        overrides["axes"] = args.axis
    if args.epochs is not None:
        overrides["epochs"] = args.epochs
    config = resolve_config(args.preset, args.config, overrides)
    if args.show_params:
        print(format_parameter_table(build_model(config)))
        return 0
    if not args.data or not args.out:
        raise UserFacingError("train needs --data PATH... and --out MODEL_DIR (or --show-params)")
    out = Path(args.out)
    if (out / "model.json").exists() and not args.force:
        raise UserFacingError(f"{out}: already holds a model; remove it or pass --force to replace it")
    require_writable_dir(out, "--out")  # before training, not after it
    model = build_model(config)
    data = load_training_data(args.data, model.axes)
    for item in data.skipped:
        print(f"skipped {item['file']}: {item['reason']}", file=sys.stderr)
    cancel = CancelToken()
    with cancel_on_signals(cancel, "stopping after this step; the best model so far is kept"):
        result = train(data, config, TextProgress(sys.stderr), initial=model, cancel=cancel)
    try:
        save_model(out, result, config, data, name=args.name, overwrite=args.force)
    except OSError as exc:
        out = _rescue(result, config, data, args, out, exc)
    val = result.best_val
    how = "interrupted, best so far" if result.cancelled else result.stopped_because
    print(f"model written to {out} ({how})")
    print(f"wall time {result.wall_s:.1f} s; best epoch {result.best_epoch} of {len(result.history) - 1}")
    print(
        f"validation J {val['loss']:.4f}  (MSE {val['mse']:.4f}, 1-rho {val['one_minus_rho']:.4f}, "
        f"penalty {val['penalty']:.4f}) on {', '.join(result.val_names)}"
    )
    axes = [AXES[a] for a in result.model.axes]
    for flight in val["flights"]:
        cells = [
            f"{axis} " + "/".join("-" if r is None else f"{r:.2f}" for r in row)
            for axis, row in zip(axes, flight["rho"], strict=True)
        ]
        print(f"  {flight['flight']}: J {flight['loss']:.4f}; rho P/I/D: " + ", ".join(cells))
    return 130 if result.cancelled else 0
