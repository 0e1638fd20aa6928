"""The architecture's contracts (pyproject.toml, [tool.importlinter]; docs/architecture.md): they hold, each
one fails when a forbidden import is added, and no package imports back into another that imports it.

The failing cases run import-linter on a copy of the source with one probe module added, so the real
tree is never touched.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("neurocf_common", "training", "crazyflie_sim", "flightlab", "groundstation")
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint(root: Path, *contracts: str) -> subprocess.CompletedProcess:
    args = [str(LINT_IMPORTS), "--no-cache"] + [f"--contract={c}" for c in contracts]
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run(args, cwd=root, capture_output=True, text=True, timeout=240, env=env)


def test_the_contracts_hold():
    done = _lint(REPO_ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "BROKEN" not in done.stdout and done.stdout.count("KEPT") == 5


@pytest.fixture(scope="module")
def source_copy(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("tree")
    for package in PACKAGES:
        shutil.copytree(REPO_ROOT / package, root / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO_ROOT / "pyproject.toml", root / "pyproject.toml")
    return root


# contract id, the module added, the forbidden import it makes
PROBES = [
    ("layers", "training/probe_layers.py", "import groundstation.flight.fly\n"),
    ("layers", "crazyflie_sim/probe_layers.py", "from groundstation.crazyflie import link\n"),
    ("layers", "neurocf_common/probe_layers.py", "import training.pid\n"),
    ("core-without-simulator", "groundstation/flight/probe_sim.py", "import crazyflie_sim.physics\n"),
    ("core-without-simulator", "groundstation/tui/probe_sim.py", "import flightlab.headless\n"),
    ("core-without-textual", "groundstation/flight/probe_ui.py", "import textual.app\n"),
    ("core-without-textual", "crazyflie_sim/probe_ui.py", "import textual_serve\n"),
    (
        "tui-without-wire-formats",
        "groundstation/tui/probe_wire.py",
        "from neurocf_common.protocols import usb\n",
    ),
    ("tui-without-wire-formats", "groundstation/tui/probe_cflib.py", "import cflib.crtp\n"),
    ("training-alone", "training/probe_alone.py", "import serial\n"),
]


@pytest.mark.parametrize("contract, module, line", PROBES, ids=[p[1] for p in PROBES])
def test_each_contract_fails_when_a_forbidden_import_is_added(source_copy, contract, module, line):
    probe = source_copy / module
    probe.write_text(line)
    try:
        done = _lint(source_copy, contract)
    finally:
        probe.unlink()
    assert done.returncode != 0, done.stdout
    assert "BROKEN" in done.stdout and module.removesuffix(".py").replace("/", ".") in done.stdout


def _package_edges(graph, names: list[str]) -> set[tuple[str, str]]:
    return {
        (a, b)
        for a in names
        for b in names
        if a != b and graph.direct_import_exists(importer=a, imported=b, as_packages=True)
    }


def _cycle(edges: set[tuple[str, str]]) -> list[str] | None:
    """A cycle in the directed graph ``edges`` (as a list of nodes), or None."""
    nodes = {n for edge in edges for n in edge}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for a, b in edges:
            if a != node:
                continue
            if state.get(b) == 1:
                return path[path.index(b) :] + [b]
            if b not in state:
                found = visit(b)
                if found:
                    return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(nodes):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_no_cycle_between_packages():
    graph = grimp.build_graph(*PACKAGES)
    top = _package_edges(graph, list(PACKAGES))
    # the CLI plugs the simulator and the lab in (their commands, the registration): that is the only
    # arrow from the ground station to them, and it is a leaf of the ground station
    top -= {("groundstation", "crazyflie_sim"), ("groundstation", "flightlab")}
    assert _cycle(top) is None, _cycle(top)
    for parent in ("groundstation", "crazyflie_sim", "training"):
        children = sorted(m for m in graph.find_children(parent) if graph.find_children(m))
        edges = _package_edges(graph, children)
        assert _cycle(edges) is None, f"{parent}: {_cycle(edges)}"
