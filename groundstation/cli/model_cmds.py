"""``groundstation export``, ``import-tinysnn`` and ``replay``: moving models between forms, and the
open-loop replay of a flight log that proves the reference network exact."""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

from neurocf_common.atomic import check_output_dir, check_output_file
from neurocf_common.errors import UserFacingError

MODEL_HELP = "model directory, .snnw blob, 'pid[:gains]' or 'tinysnn:PATH'"


def register(subparsers: argparse._SubParsersAction) -> None:
    export = subparsers.add_parser("export", help="write a model's weights as a blob or a C header")
    export.add_argument("model", help=MODEL_HELP)
    export.add_argument("--out", required=True, type=Path, help="output file")
    export.add_argument(
        "--format",
        choices=("blob", "c-header", "nir"),
        default="blob",
        help="blob: the deck's weight blob; c-header: the same as a C array; nir: a NIR graph (docs/nir.md)",
    )
    export.add_argument("--name", default="snn_default_blob", help="C array name for --format c-header")
    export.set_defaults(handler=_export)

    tiny = subparsers.add_parser(
        "import-tinysnn", help="import the authors' model_v2.pt as a model directory"
    )
    tiny.add_argument("state_dict", type=Path, help="the authors' PyTorch state dict (model_v2.pt)")
    tiny.add_argument("--out", required=True, type=Path, help="model directory to create")
    tiny.add_argument("--name", default=None, help="model name (default: tinysnn-<file stem>)")
    tiny.add_argument("--force", action="store_true", help="replace a model already in --out")
    tiny.set_defaults(handler=_import_tinysnn)

    replay = subparsers.add_parser("replay", help="run a model open loop over every record of a flight log")
    replay.add_argument("--model", required=True, help=MODEL_HELP)
    replay.add_argument("--log", required=True, type=Path, help="µSD usdlog (or dataset) to replay")
    replay.add_argument("--out", required=True, type=Path, help="CSV to write (golden-trace columns)")
    replay.add_argument(
        "--internal", type=Path, default=None, help="also write the internal spike trace here"
    )
    replay.add_argument("--internal-axis", choices=("roll", "pitch", "yaw"), default="roll")
    replay.add_argument("--internal-steps", type=int, default=200, help="steps in the internal trace")
    replay.set_defaults(handler=_replay)


def _export(args: argparse.Namespace) -> int:
    from training.models import resolve_model, write_bytes_atomic
    from training.replay import write_text_atomic
    from training.snn.blob import write_blob
    from training.snn.c_header import c_header

    check_output_file(args.out, "the export")
    model = resolve_model(args.model)
    if model.params is None:
        raise UserFacingError(f"{args.model}: the PID has no weights to export")
    blob = write_blob(model.params)
    if args.format == "nir":
        from training.nir import export_nir

        graph = export_nir(model.params, args.out)
        print(f"wrote {args.out} (nir, {len(graph.nodes)} top-level nodes; see docs/nir.md for the mapping)")
        return 0
    if args.format == "blob":
        write_bytes_atomic(args.out, blob)
    else:
        try:
            text = c_header(blob, args.name, source=model.name)
        except ValueError as exc:
            raise UserFacingError(f"--name: {exc}") from None
        write_text_atomic(args.out, text)
    print(
        f"wrote {args.out} ({args.format}, {len(blob)}-byte blob, sha256 {hashlib.sha256(blob).hexdigest()})"
    )
    return 0


def _import_tinysnn(args: argparse.Namespace) -> int:
    from training.models import sha256_file, write_model_dir
    from training.tinysnn import import_tinysnn

    check_output_dir(args.out, "the model directory")
    params = import_tinysnn(args.state_dict)
    name = args.name or f"tinysnn-{args.state_dict.stem}"
    source = {
        "kind": "tinysnn",
        "file": args.state_dict.name,
        "sha256": sha256_file(args.state_dict),
        "mapping": "GOLDEN.md section 7 (tinysnn@f90c666)",
    }
    model = write_model_dir(args.out, params, name, source=source, overwrite=args.force)
    print(f"wrote model {name!r} to {model.path}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from training.models import resolve_model
    from training.replay import (
        internal_csv_text,
        load_replay_inputs,
        replay_csv_text,
        replay_terms,
        runs_yaw,
        write_text_atomic,
    )
    from training.snn.params import AXES

    _check_replay_outputs(args)
    model = resolve_model(args.model)
    inputs = load_replay_inputs(args.log)
    started = time.perf_counter()
    terms = replay_terms(model, inputs)
    elapsed = time.perf_counter() - started
    write_text_atomic(args.out, replay_csv_text(inputs, terms, with_yaw=runs_yaw(model) and inputs.has_yaw))
    print(f"replayed {len(terms)} steps of {args.log} through {model.name} in {elapsed:.2f} s -> {args.out}")
    if args.internal is not None:
        if args.internal_steps < 1:
            raise UserFacingError("--internal-steps must be at least 1")
        axis = AXES.index(args.internal_axis)
        write_text_atomic(args.internal, internal_csv_text(model, inputs, axis, args.internal_steps))
        print(f"wrote the {args.internal_axis} internal trace to {args.internal}")
    return 0


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except (OSError, RuntimeError):  # RuntimeError: a symlink loop (Python 3.11, 3.12)
        return False


def _check_replay_outputs(args: argparse.Namespace) -> None:
    """Before the replay runs: the outputs can be written and none of them is the log (or each other)."""
    outputs = [("--out", args.out)] + ([("--internal", args.internal)] if args.internal is not None else [])
    for flag, path in outputs:
        if _same_file(path, args.log):
            raise UserFacingError(f"{flag} {path} is the log being replayed; choose another file")
        check_output_file(path, f"the replay's {flag}")
    if args.internal is not None and _same_file(args.out, args.internal):
        raise UserFacingError(f"--out and --internal are the same file ({args.out}); choose two files")
