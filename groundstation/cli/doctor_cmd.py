"""``groundstation doctor``: what is installed and working, each with a remedy."""

from __future__ import annotations

import argparse
import json

from groundstation.doctor import as_dicts, run_checks


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("doctor", help="check what is installed and working")
    parser.add_argument("--json", action="store_true", help="print the checks as JSON")
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    checks = run_checks()
    if args.json:
        print(json.dumps(as_dicts(checks), indent=2))
    else:
        width = max(len(check.name) for check in checks)
        for check in checks:
            mark = "ok " if check.ok else "MISSING"
            line = f"{mark:7} {check.name:{width}}  {check.detail}"
            if not check.ok and check.remedy:
                line += f"\n        {'':{width}}  remedy: {check.remedy}"
            print(line)
    required_missing = [c for c in checks if not c.ok and not c.name.startswith("data:")]
    return 1 if required_missing else 0
