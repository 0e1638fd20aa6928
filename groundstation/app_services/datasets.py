"""Finding datasets under a folder for browsing: every directory holding a ``manifest.json``, with the
summary ``open_dataset(...).summary()`` gives (or the problem that kept it from opening)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from neurocf_common.errors import UserFacingError
from training.data.dataset import MANIFEST_NAME, open_dataset

MAX_DEPTH = 3


@dataclass(frozen=True)
class DatasetEntry:
    path: Path
    summary: dict | None
    problem: str = ""


def find_datasets(root: Path, max_depth: int = MAX_DEPTH) -> list[Path]:
    """Dataset directories under ``root`` (``root`` itself included), at most ``max_depth`` levels down."""
    if not root.is_dir():
        return []
    found = []
    frontier = [(root, 0)]
    while frontier:
        folder, depth = frontier.pop()
        if (folder / MANIFEST_NAME).is_file():
            found.append(folder)
            continue
        if depth < max_depth:
            try:
                children = [c for c in folder.iterdir() if c.is_dir() and not c.name.startswith(".")]
            except OSError:
                continue
            frontier.extend((c, depth + 1) for c in children)
    return sorted(found)


def describe(path: Path) -> DatasetEntry:
    """The dataset's summary, or the reason it cannot be opened (an unclosed recording is shown as such)."""
    try:
        return DatasetEntry(path, open_dataset(path).summary())
    except UserFacingError as exc:
        try:
            return DatasetEntry(path, open_dataset(path, recover=True).summary(), str(exc))
        except UserFacingError:
            return DatasetEntry(path, None, str(exc))
