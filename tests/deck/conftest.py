"""Fixtures of the deck tests: the host builds of deck_firmware (built once per session) and blobs."""

from __future__ import annotations

from pathlib import Path

import pytest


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
