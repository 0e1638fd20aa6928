"""The code version a trained model records: a hash of the source that decides what training writes.

``code_version()`` is ``src-`` and the first 16 hex digits of a sha256 over every module of the
``training`` package that the training entry points import (``ENTRY_MODULES``, followed through their
module-level imports, transitively, with the packages they sit in): the network and its fused autograd
node (``training/snn``), the training loop, loss, windows, config and presets, the PID that makes the
targets, the data loaders and the synthetic flights, the model-directory and blob writers. Each module
contributes its name and its syntax tree with docstrings removed, printed back as source
(``ast.unparse``), so comments, docstrings and formatting do not count, and a change to any statement
does. A module that training starts to import is covered from then on, with nothing to list by hand.

Why not the git commit: the commit moves with every change anywhere in the repository (and
``--dirty`` flips as soon as a retrain overwrites the committed model), so two runs of the same recipe
on the same training code wrote different ``model.json`` files, hence different blobs (the blob's
``model_id`` hashes ``model.json``). This hash moves only when training can change, which is what the
committed models are checked against (``tests/repro``).

``neurocf_common`` is left out on purpose: its modules (errors, progress events, paths) carry messages
and locations, never numbers.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

PACKAGE = "training"
ENTRY_MODULES = ("training.train", "training.recipes.recipe")
PREFIX = "src-"
ROOT = Path(__file__).resolve().parent.parent  # the directory holding the training package


def _module_file(name: str, root: Path) -> Path | None:
    """The source file of the module ``name`` below ``root``, found on disk (nothing is imported)."""
    path = root.joinpath(*name.split("."))
    if (path / "__init__.py").is_file():
        return path / "__init__.py"
    return path.with_suffix(".py") if path.with_suffix(".py").is_file() else None


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                if isinstance(body[0].value.value, str):
                    node.body = body[1:] or [ast.Pass()]
    return tree


def _imported(tree: ast.Module, module: str, is_package: bool, root: Path) -> set[str]:
    """The ``training`` modules named by the module-level imports of ``tree`` (the module ``module``)."""
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)  # ``from pkg import module``
    return {name for name in found if name.split(".")[0] == PACKAGE and _module_file(name, root) is not None}


def training_sources(root: Path = ROOT) -> tuple[tuple[str, str], ...]:
    """(module name, normalised source) of every module ``code_version`` covers, sorted by name; ``root``
    is the directory holding the ``training`` package (this checkout's by default)."""
    seen: dict[str, str] = {}
    pending = list(ENTRY_MODULES)
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        path = _module_file(name, root)
        if path is None:
            raise ModuleNotFoundError(f"code_version: no source for {name}")
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        pending.extend(_imported(tree, name, path.name == "__init__.py", root))
        pending.extend(name.rsplit(".", depth)[0] for depth in range(1, name.count(".") + 1))  # its packages
        seen[name] = ast.unparse(_strip_docstrings(tree))
    return tuple(sorted(seen.items()))


def code_version(root: Path = ROOT) -> str:
    """``src-`` + 16 hex digits of the sha256 of ``training_sources(root)`` (module docstring)."""
    digest = hashlib.sha256()
    for name, source in training_sources(root):
        digest.update(name.encode() + b"\0" + hashlib.sha256(source.encode()).digest())
    return PREFIX + digest.hexdigest()[:16]
