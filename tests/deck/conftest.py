"""Fixtures of the deck tests: the host builds of deck_firmware (built once per session) and blobs."""

from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path

import pytest
from deck_test_helpers import DECK_DIR, HOST_BUILD


@pytest.fixture(scope="session")
def deck_host() -> Path:
    """deck_firmware/build/host after `make host` (fast when up to date)."""
    subprocess.run(["make", "-s", "-C", str(DECK_DIR), "host"], check=True, capture_output=True)
    return HOST_BUILD


@pytest.fixture(scope="session")
def blobgen():
    """deck_firmware/scripts/deck_blobgen.py as a module (the deck's own blob writer)."""
    spec = importlib.util.spec_from_file_location("deck_blobgen", DECK_DIR / "scripts" / "deck_blobgen.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def test_blob_path(tmp_path_factory, blobgen) -> Path:
    path = tmp_path_factory.mktemp("blobs") / "test.bin"
    path.write_bytes(blobgen.test_blob())
    return path


@pytest.fixture(scope="session")
def authors_blob_path(tmp_path_factory, shared_data) -> Path:
    """The authors' flown network as a blob, through the project's importer and blob writer."""
    from training.snn.blob import write_blob
    from training.tinysnn import import_tinysnn

    path = tmp_path_factory.mktemp("blobs") / "authors.bin"
    path.write_bytes(write_blob(import_tinysnn(shared_data / "tinysnn" / "model_v2.pt")))
    return path
