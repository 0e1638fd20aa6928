"""The console script exists, lists its subcommands, and doctor reports every check."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from groundstation.cli import COMMAND_MODULES, build_parser, main

REPO_ROOT = Path(__file__).resolve().parent.parent


def _subcommands() -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return set(sub.choices)


def test_console_script_help_lists_every_subcommand():
    script = Path(sys.executable).parent / "groundstation"
    assert script.exists(), "the editable install must provide the groundstation console script"
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    names = _subcommands()
    assert "doctor" in names
    for name in names:
        assert name in out.stdout


def test_every_command_module_registers_something():
    assert len(_subcommands()) >= len(COMMAND_MODULES)


def test_doctor_json_has_a_remedy_for_each_missing_check(capsys):
    code = main(["doctor", "--json"])
    checks = json.loads(capsys.readouterr().out)
    names = {c["name"] for c in checks}
    assert {"python", "python:torch", "python:cflib", "tool:g++", "tool:qemu-system-arm"} <= names
    for check in checks:
        if not check["ok"]:
            assert check["remedy"], f"{check['name']} is missing but has no remedy"
    required_missing = [c for c in checks if not c["ok"] and not c["name"].startswith("data:")]
    assert code == (1 if required_missing else 0)


def test_doctor_reports_a_missing_tool_with_its_package(monkeypatch):
    from groundstation import doctor

    monkeypatch.setattr(doctor.shutil, "which", lambda exe: None)
    check = doctor._system_tool("qemu-system-arm", "qemu-system-arm", "testing")
    assert not check.ok
    assert check.remedy == "apt-get install qemu-system-arm"


def test_every_cli_module_with_commands_is_wired_in():
    """A ``*_cmds`` module that defines ``register`` but is in no command table is a command nobody can
    run (``bench`` once went missing that way)."""
    from groundstation.cli.deck_cmds import DECK_COMMAND_MODULES

    wired = {m.__name__.rsplit(".", 1)[1] for m in (*COMMAND_MODULES, *DECK_COMMAND_MODULES)}
    with_commands = {
        path.stem
        for path in (REPO_ROOT / "groundstation" / "cli").glob("*.py")
        if path.stem != "__init__" and "\ndef register(" in path.read_text(encoding="utf-8")
    }
    assert with_commands - wired == set()
    assert {"bench", "experiment", "deck", "fly", "train", "evaluate"} <= _subcommands()
