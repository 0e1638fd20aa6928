"""Architecture guardrails, checked in fresh interpreters so nothing imported by other tests leaks in:

- the core (every module of ``groundstation`` except the TUI package, and all of ``training``) never
  imports Textual, so it is usable without the UI;
- ``training`` never imports ``groundstation`` (training is usable alone; the arrow points one way).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent

# Imports every module of the given packages (skipping excluded prefixes) and prints which of the
# forbidden top-level modules ended up in sys.modules, as JSON.
CHECKER = textwrap.dedent(
    """
    import importlib, json, pkgutil, sys
    packages, excluded, forbidden = json.loads(sys.argv[1])
    imported, errors = [], {}

    def skip(name):
        # a __main__ module runs its program when imported
        if name.endswith(".__main__"):
            return True
        return any(name == ex or name.startswith(ex + ".") for ex in excluded)

    def walk(name):
        # iter_modules lists a package's modules without importing them (walk_packages would import
        # every subpackage, the excluded ones too)
        try:
            module = importlib.import_module(name)
            imported.append(name)
        except Exception as exc:
            errors[name] = repr(exc)
            return
        for info in pkgutil.iter_modules(getattr(module, "__path__", []), prefix=name + "."):
            if not skip(info.name):
                walk(info.name)

    for name in packages:
        walk(name)
    loaded = sorted(f for f in forbidden if f in sys.modules)
    print(json.dumps({"imported": imported, "errors": errors, "forbidden_loaded": loaded}))
    """
)


def run_checker(packages, excluded, forbidden, extra_path: Path | None = None) -> dict:
    env_path = [str(REPO_ROOT)] + ([str(extra_path)] if extra_path else [])
    code = f"import sys; sys.path[:0] = {env_path!r}\n" + CHECKER
    out = subprocess.run(
        [sys.executable, "-c", code, json.dumps([packages, excluded, forbidden])],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=REPO_ROOT,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_core_never_imports_textual():
    result = run_checker(["groundstation", "training"], ["groundstation.tui"], ["textual"])
    assert not result["errors"], f"core modules failed to import: {result['errors']}"
    assert "groundstation.cli" in result["imported"]
    assert result["forbidden_loaded"] == [], "a core module imports textual"


def test_training_never_imports_groundstation():
    result = run_checker(["training"], [], ["groundstation"])
    assert not result["errors"], f"training modules failed to import: {result['errors']}"
    assert result["forbidden_loaded"] == [], "training imports the ground station"


def test_checker_catches_a_core_module_that_imports_textual(tmp_path):
    # A throwaway package standing in for a core module that breaks the rule: the checker must see it.
    bad = tmp_path / "fakecore"
    bad.mkdir()
    (bad / "__init__.py").write_text("")
    (bad / "widget.py").write_text("import textual.app\n")
    result = run_checker(["fakecore"], [], ["textual"], extra_path=tmp_path)
    assert result["forbidden_loaded"] == ["textual"]


def test_the_core_never_loads_the_simulator_at_run_time():
    # import-linter reads the source (tests/test_architecture.py); this also catches an import hidden in
    # a string or a plugin lookup: every core module loaded, and the simulator still absent.
    result = run_checker(
        ["groundstation"], ["groundstation.cli", "groundstation.tui"], ["crazyflie_sim", "flightlab"]
    )
    assert not result["errors"], f"core modules failed to import: {result['errors']}"
    assert "groundstation.flight.fly" in result["imported"]
    assert result["forbidden_loaded"] == [], "a core module loads the simulator"


def test_the_simulator_never_loads_the_ground_station_or_textual():
    result = run_checker(["crazyflie_sim", "neurocf_common"], [], ["groundstation", "flightlab", "textual"])
    assert not result["errors"], f"simulator modules failed to import: {result['errors']}"
    assert "crazyflie_sim.deck.bridge" in result["imported"]
    assert result["forbidden_loaded"] == []
