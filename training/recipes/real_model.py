"""Build ``models/real/`` (``make train-real``) from ``real_model.yaml``, reproducibly.

    python -m training.recipes.real_model --data-root SUITE [--recipe FILE] [--out DIR]

SUITE is the authors' flight suite (``../shared/data/crazyflie-suite``); the recipe lists the training
flights relative to it, fixes ``created`` and trains with the ``real`` preset (``real.yaml``, which also
names the flights held out for the evaluation). The same as ``groundstation train --preset real --data
FLIGHTS --name real``, except that ``created`` is the recipe's, so a rerun writes the same files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import MODELS
from training.models import sha256_file
from training.recipes import recipe
from training.recipes.default_model import report

RECIPE = Path(__file__).with_name("real_model.yaml")
DEFAULT_OUT = MODELS / "real"


def build(data_root: Path, recipe_path: Path = RECIPE, out: Path = DEFAULT_OUT, progress=None) -> Path:
    """Train and write the model directory; returns the path of its blob."""
    return recipe.build(recipe_path, out, progress, data_root=data_root)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.recipes.real_model", description=__doc__)
    parser.add_argument("--data-root", type=Path, required=True, metavar="SUITE")
    parser.add_argument("--recipe", type=Path, default=RECIPE)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    try:
        blob = build(args.data_root, args.recipe, args.out, report)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{blob}: {blob.stat().st_size} bytes, sha256 {sha256_file(blob)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
