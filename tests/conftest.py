"""Fixtures shared by the whole suite.

The real flight data of the paper's authors lives beside the project in
``../shared/data`` and is never copied into it. Tests that need it take the
``shared_data`` fixture, which skips with a clear reason when it is absent, so a
fresh clone without it still passes.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent


def shared_data_dir() -> Path:
    """Where the authors' data is expected (override with NEURO_CF_SHARED_DATA)."""
    override = os.environ.get("NEURO_CF_SHARED_DATA")
    return Path(override) if override else REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not (path / "README.md").is_file():
        pytest.skip(f"real flight data not present at {path} (see docs/architecture.md)")
    return path
