"""Build the shipped default model, ``models/default/``, from ``default.yaml``, reproducibly.

    python -m training.recipes.default_model [--recipe FILE] [--out DIR]

The flights are synthetic (``training.data.synthetic``, seeds from the recipe), so no data file is needed
and nothing outside the repository is read. The recipe fixes ``created``, every seed and the config
(``training.recipes.recipe``); a rerun on the same code writes the same ``model.json``, ``weights.snnw``
and ``checkpoint.pt`` (same sha256), whatever the machine's load.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DEFAULT_MODEL
from training.models import sha256_file
from training.recipes import recipe

RECIPE = Path(__file__).with_name("default.yaml")
DEFAULT_OUT = DEFAULT_MODEL


def build(recipe_path: Path = RECIPE, out: Path = DEFAULT_OUT, progress=None) -> Path:
    """Train and write the model directory; returns the path of its blob."""
    return recipe.build(recipe_path, out, progress)


def report(event) -> None:
    """Progress on stderr: one line per epoch and the start and end."""
    if event.kind != "progress" or "val_loss" in event.data:
        print(f"{event.kind}: {event.message}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.recipes.default_model", description=__doc__)
    parser.add_argument("--recipe", type=Path, default=RECIPE)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    try:
        blob = build(args.recipe, args.out, report)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{blob}: {blob.stat().st_size} bytes, sha256 {sha256_file(blob)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
