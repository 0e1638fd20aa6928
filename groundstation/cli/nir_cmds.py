"""``groundstation import-nir`` and ``nir-crosscheck``: NIR graphs back into model directories, and the
comparison of an export with simulators nobody here wrote (``docs/nir.md``)."""

from __future__ import annotations

import argparse
from pathlib import Path

MODEL_HELP = "model directory, .snnw blob or 'tinysnn:PATH'"


def register(subparsers: argparse._SubParsersAction) -> None:
    imp = subparsers.add_parser("import-nir", help="import a NIR graph written by 'export --format nir'")
    imp.add_argument("graph", type=Path, help="the .nir file")
    imp.add_argument("--out", required=True, type=Path, help="model directory to create")
    imp.add_argument("--name", default=None, help="model name (default: nir-<file stem>)")
    imp.add_argument("--force", action="store_true", help="replace a model already in --out")
    imp.set_defaults(handler=_import_nir)

    check = subparsers.add_parser(
        "nir-crosscheck", help="run a model's NIR export in Spyx and snnTorch and compare with the reference"
    )
    check.add_argument("--model", required=True, help=MODEL_HELP)
    check.add_argument("--log", required=True, type=Path, help="flight log (usdlog or dataset directory)")
    check.add_argument("--axis", default="roll", choices=("roll", "pitch", "yaw"))
    check.add_argument("--steps", type=int, default=None, help="only the first N steps")
    check.add_argument("--consumer", action="append", choices=("snntorch", "spyx"), help="only this consumer")
    check.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    check.set_defaults(handler=_crosscheck)


def _import_nir(args: argparse.Namespace) -> int:
    from neurocf_common.atomic import check_output_dir
    from training.models import sha256_file, write_model_dir
    from training.nir import import_nir

    check_output_dir(args.out, "the model directory")
    params = import_nir(args.graph)
    name = args.name or f"nir-{args.graph.stem}"
    source = {
        "kind": "nir",
        "file": args.graph.name,
        "sha256": sha256_file(args.graph),
        "mapping": "docs/nir.md (training.nir.importer)",
    }
    model = write_model_dir(args.out, params, name, source=source, overwrite=args.force)
    print(f"wrote model {name!r} to {model.path}")
    return 0


def _crosscheck(args: argparse.Namespace) -> int:
    import json

    from training.nir.crosscheck import CONSUMERS, format_report, run_crosscheck

    wanted = {name: None for name in (args.consumer or CONSUMERS)}
    check = run_crosscheck(args.model, args.log, args.axis, args.steps, wanted)
    print(format_report(check))
    if args.json is not None:
        args.json.write_text(json.dumps(check.as_dict(), indent=2) + "\n")
    return 0
