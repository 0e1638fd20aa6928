"""Training reproducibility: one small recipe built twice gives the same files, whatever the process's
torch thread setting; the code version moves with a change to training code and only then."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import torch

from training.models import CHECKPOINT_FILE, MODEL_JSON, WEIGHTS_FILE, load_model_dir
from training.provenance import ROOT, code_version, training_sources
from training.recipes.recipe import build

# The shipped network's size and generator (the full-size fused node, stratified draws, fixed readout
# leaks, band-limited D target), a few short steps: the same code paths as make default-model.
SMALL_RECIPE = """\
name: repro-small
created: "2026-01-01T00:00:00Z"
synthetic: {seed: 7, n_flights: 3, duration_s: 9.0, kind: mixed}
train:
  seed: 5
  epochs: 2
  batches_per_epoch: 2
  batch_size: 4
  window_steps: 64
  val_max_steps: 300
  patience: 5
  rng_kind: ctrhash32s
  readout_tau: {p: 0.2, d: 0.3}
  d_target_cutoff_hz: 20.0
"""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_recipe_built_twice_gives_the_same_blob_model_json_and_checkpoint(tmp_path):
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(SMALL_RECIPE)
    before = torch.get_num_threads()
    digests = []
    try:
        for index, threads in enumerate((1, 2)):  # two process defaults: training must set its own
            torch.set_num_threads(threads)
            blob = build(recipe, tmp_path / f"out{index}")
            assert torch.get_num_threads() == threads  # and put the caller's back
            digests.append({name: _sha256(blob.parent / name) for name in (WEIGHTS_FILE, MODEL_JSON)})
            digests[-1]["checkpoint"] = _sha256(blob.parent / CHECKPOINT_FILE)
    finally:
        torch.set_num_threads(before)
    print("sha256 of the two builds:", digests)
    assert digests[0] == digests[1]
    meta = load_model_dir(tmp_path / "out0").meta
    assert meta["training"]["code_version"] == code_version()
    assert meta["training"]["best_epoch"] > 0  # it trained: a build that learns nothing proves little


def _copy_of_training(tmp_path: Path) -> Path:
    root = tmp_path / "checkout"
    shutil.copytree(ROOT / "training", root / "training", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_the_code_version_ignores_comments_docstrings_and_layout(tmp_path):
    root = _copy_of_training(tmp_path)
    assert code_version(root) == code_version()
    loss = root / "training" / "loss.py"
    text = loss.read_text()
    text = text.replace('"""The training loss:', '"""Reworded: the training loss:', 1)
    text = text.replace("EPS = 1e-8\n", "EPS = 1e-8  # a comment\n\n", 1)
    text = text.replace(
        "    pred_n, targ_n = prediction / scale, target / scale\n",
        "    pred_n, targ_n = (\n        prediction / scale,\n        target / scale,\n    )\n",
        1,
    )
    loss.write_text(text)
    assert code_version(root) == code_version()


def test_the_code_version_moves_with_any_statement_of_training_code(tmp_path):
    root = _copy_of_training(tmp_path)
    names = dict(training_sources())
    for module in (
        "training.snn.fused",
        "training.train",
        "training.loss",
        "training.windows",
        "training.data.synthetic",
        "training.config",
        "training.snn.blob",
        "training.pid",
    ):
        assert module in names, module
    changed = set()
    for relative, old, new in (
        ("training/loss.py", "EPS = 1e-8", "EPS = 1e-9"),
        ("training/snn/fused.py", "CHECKPOINT_STEPS = 16", "CHECKPOINT_STEPS = 8"),
        ("training/data/synthetic.py", "GROUND_S = 1.0", "GROUND_S = 1.5"),
    ):
        path = root / relative
        original = path.read_text()
        assert old in original
        path.write_text(original.replace(old, new, 1))
        changed.add(code_version(root))
        path.write_text(original)
    assert len(changed) == 3 and code_version() not in changed
    # A module that training starts to import is covered without being listed anywhere.
    (root / "training" / "extra_step.py").write_text("SCALE = 2.0\n")
    train = root / "training" / "train.py"
    train.write_text(
        train.read_text().replace(
            "import numpy as np\n", "import numpy as np\n\nimport training.extra_step\n", 1
        )
    )
    assert "training.extra_step" in dict(training_sources(root))
    assert code_version(root) != code_version()
