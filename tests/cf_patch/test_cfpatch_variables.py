"""variables.yaml, docs/cf-patch-variables.md and the driver's registrations are one list, and names kept
from the authors' firmware keep their types."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
KINDS = {"log", "param", "param_ro"}
CTYPES = {"uint8_t", "uint16_t", "uint32_t", "int8_t", "int16_t", "int32_t", "float"}


@pytest.fixture(scope="module")
def declared() -> list[dict]:
    data = yaml.safe_load((REPO / "cf_firmware_patch/variables.yaml").read_text())
    assert data["version"] == 1
    return data["variables"]


@pytest.fixture(scope="module")
def registered(host_build: Path) -> list[list[str]]:
    """(group.name, kind, type[, boot value]) in registration order, from the driver built on stand-ins."""
    out = subprocess.run(
        [str(host_build / "test_deck_driver_uart1"), "--toc"], capture_output=True, text=True, check=True
    ).stdout
    return [line.split() for line in out.splitlines()]


def test_yaml_entries_are_complete(declared: list[dict]) -> None:
    names = [f"{v['group']}.{v['name']}" for v in declared]
    assert len(names) == len(set(names))
    for v in declared:
        assert v["kind"] in KINDS and v["type"] in CTYPES and v["origin"] in {"authors", "patch"}, v
        assert v["meaning"].strip(), v
        assert ("default" in v) == v["kind"].startswith("param"), v


def test_yaml_matches_the_driver_registrations(declared: list[dict], registered: list[list[str]]) -> None:
    assert [f"{v['group']}.{v['name']}" for v in declared] == [r[0] for r in registered]
    for v, r in zip(declared, registered, strict=True):
        assert (v["kind"], v["type"]) == (r[1], r[2]), (v, r)
        if v["kind"] != "log":
            assert float(r[3]) == float(v["default"]), (v, r)


def test_doc_table_matches_yaml(declared: list[dict]) -> None:
    doc = (REPO / "docs/cf-patch-variables.md").read_text()
    rows = re.findall(r"^\| `([\w.]+)` \| (\w+) \| (\w+) \| ([^|]*) \| (\w+) \|", doc, flags=re.M)
    assert [(f"{v['group']}.{v['name']}", v["type"], v["kind"], v["origin"]) for v in declared] == [
        (name, ctype, kind, origin) for name, ctype, kind, _, origin in rows
    ]
    for v, row in zip(declared, rows, strict=True):
        if "default" in v:
            assert float(row[3]) == float(v["default"]), row


def test_authors_names_keep_their_types(declared: list[dict], shared_data: Path) -> None:
    toc_dir = shared_data / "crazyflie-suite/toc_cache"
    log_toc = json.loads((toc_dir / "91B1FCA8.json").read_text())
    param_toc = json.loads((toc_dir / "5FDBF7E7.json").read_text())
    kept = [v for v in declared if v["origin"] == "authors"]
    assert len(kept) >= 15
    for v in kept:
        toc = log_toc if v["kind"] == "log" else param_toc
        element = toc.get(v["group"], {}).get(v["name"])
        assert element is not None, f"{v['group']}.{v['name']} is not in the authors' TOC"
        assert element["ctype"] == v["type"], (v, element["ctype"])
        if v["kind"] != "log":
            assert element["access"] == (1 if v["kind"] == "param_ro" else 0), v
    # and no authors' snn_pid name was dropped
    assert {n for n in log_toc["snn_pid"]} <= {v["name"] for v in kept if v["group"] == "snn_pid"}
    for n in ("roll_output", "roll_output_snn", "pitch_output", "pitch_output_snn"):
        assert any(v["group"] == "pid_rate" and v["name"] == n for v in kept), n
