"""Issue #18: a fuzz test over the CLI's file-reading commands with generated damaged files.

Every command that reads a user's file gets deterministic damaged versions of a valid input (cut at many
points, bytes flipped, zeroed, garbage appended, replaced by noise, emptied; manifest fields given wrong
values; special files: FIFO, directory, symlink loop, /dev/zero, a missing path). Each case runs
``groundstation.cli.main`` in this process with a timeout and must end with: a known exit code (0, 1, 2),
no traceback and no escaping exception, at most one error line on stderr (exactly one when it failed;
``warning:`` lines and import-usd's closing count aside), and nothing changed outside the case's output
path. The count of generated inputs per command is printed (``-s``) and kept in ``COUNTS``.
"""

from __future__ import annotations

import json
import os
import random
import shutil
from collections import Counter
from pathlib import Path

import pytest
from input_safety_helpers import make_fifo, run_cli, tree_state, write_small_usdlog

from neurocf_common.paths import DEFAULT_MODEL

CASE_TIMEOUT_S = 30.0
KNOWN_CODES = {0, 1, 2}
COUNTS: Counter = Counter()
SEED = 18


# ------------------------------------------------------------------------------------ valid inputs


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz_bases")
    from training.data.synthetic import write_synthetic_dataset
    from training.models import resolve_model, write_model_dir
    from training.nir import export_nir

    log = write_small_usdlog(root / "log00", 400)
    (dataset,) = write_synthetic_dataset(root / "synth", 1, 1, 2.0)
    params = resolve_model(str(DEFAULT_MODEL)).params
    model_dir = write_model_dir(root / "model", params, "fuzz").path
    blob = root / "w.snnw"
    shutil.copy(model_dir / "weights.snnw", blob)
    nir_file = root / "m.nir"
    export_nir(params, nir_file)
    pt = _state_dict_pt(root / "model_v2.pt")
    run_csv = root / "run_000.csv"
    lines = ["time_s,x,y,z,target_x,target_y,target_z"]
    lines += [f"{k * 0.01:.2f},0.0,0.0,{min(k, 100) * 0.005:.3f},0.0,0.0,0.5" for k in range(300)]
    run_csv.write_text("\n".join(lines) + "\n")
    side = {"format": "neuro-cf-run/1", "controller": "pid", "failed": False, "failure": "", "commands": []}
    side["commands"] = [{"time_s": 0.0, "kind": "takeoff", "target": [0, 0, 0.5], "duration_s": 1.0}]
    run_csv.with_suffix(".json").write_text(json.dumps(side))
    return {
        "log": log,
        "dataset": dataset,
        "model": model_dir,
        "blob": blob,
        "nir": nir_file,
        "pt": pt,
        "run": run_csv,
    }


def _state_dict_pt(path):
    import torch

    from training.tinysnn import REQUIRED_KEYS

    state = {}
    for key in REQUIRED_KEYS:
        if key.endswith("_gain") or key.endswith("out.neuron.leak_v"):
            shape = (1,)
        elif key == "derivative.deriv_output_weights" or ".l1." in key or ".l2." in key:
            shape = (80,)
        else:
            shape = (40,)
        state[key] = torch.full(shape, 0.25)
    torch.save(state, path)
    return path


# ---------------------------------------------------------------------------------- damaged inputs


def byte_damage(data: bytes, rng: random.Random, n_random: int) -> list[tuple[str, bytes]]:
    """Named damaged copies of ``data``: cuts, flips, zeroed runs, garbage, noise, empty."""
    out = [("empty", b""), ("one byte", data[:1]), ("noise", rng.randbytes(len(data) or 16))]
    for fraction in (0.1, 0.5, 0.9):
        out.append((f"cut at {fraction:.0%}", data[: int(len(data) * fraction)]))
    out.append(("last byte cut", data[:-1]))
    out.append(("garbage appended", data + rng.randbytes(64)))
    for k in range(n_random):
        damaged = bytearray(data)
        kind = k % 3
        if kind == 0 and damaged:
            for _ in range(rng.randint(1, 4)):
                damaged[rng.randrange(len(damaged))] ^= 1 << rng.randrange(8)
            out.append((f"flips {k}", bytes(damaged)))
        elif kind == 1 and damaged:
            start = rng.randrange(len(damaged))
            damaged[start : start + rng.randint(1, 64)] = bytes(min(64, len(damaged) - start))
            out.append((f"zeroed {k}", bytes(damaged)))
        else:
            out.append((f"cut {k}", data[: rng.randrange(max(1, len(data)))]))
    return out


SPECIALS = ("fifo", "directory", "symlink loop", "dev zero", "missing")


def place_special(path: Path, kind: str) -> None:
    if kind == "fifo":
        make_fifo(path)
    elif kind == "directory":
        path.mkdir()
    elif kind == "symlink loop":
        os.symlink(path.name, path)
    elif kind == "dev zero":
        os.symlink("/dev/zero", path)


def file_cases(base: Path, rng: random.Random, n_random: int):
    """(name, builder): the builder writes the damaged file at a given path."""
    data = base.read_bytes()
    cases = [
        (name, lambda p, d=damaged: p.write_bytes(d)) for name, damaged in byte_damage(data, rng, n_random)
    ]
    cases += [(kind, lambda p, k=kind: place_special(p, k)) for kind in SPECIALS]
    return cases


MANIFEST_VALUES = [
    "x",
    "",
    -1,
    0,
    1e308,
    float("nan"),
    None,
    True,
    [],
    {},
    [1, 2],
    {"a": 1},
    "../../etc/passwd",
]
MANIFEST_KEYS = [
    "format",
    "format_version",
    "complete",
    "channels",
    "rate_hz",
    "synchronous",
    "chunk_file",
    "n_samples",
    "n_chunks",
    "files",
    "source",
    "name",
    "notes",
    "repaired",
]


def dataset_cases(base: Path, rng: random.Random, n_random: int):
    """(name, builder): the builder copies the dataset to a path and damages it."""
    chunks = (base / "samples.chunks").read_bytes()
    manifest_text = (base / "manifest.json").read_text()
    cases = []

    def copy(path):
        shutil.copytree(base, path)

    for name, damaged in byte_damage(chunks, rng, n_random):

        def build(path, d=damaged):
            copy(path)
            (path / "samples.chunks").write_bytes(d)

        cases.append((f"chunks {name}", build))
    for name, damaged in byte_damage(manifest_text.encode(), rng, max(3, n_random // 3)):

        def build(path, d=damaged):
            copy(path)
            (path / "manifest.json").write_bytes(d)

        cases.append((f"manifest {name}", build))
    for _ in range(n_random):
        key, value = rng.choice(MANIFEST_KEYS), rng.choice(MANIFEST_VALUES)

        def build(path, key=key, value=value):
            copy(path)
            manifest = json.loads(manifest_text)
            manifest[key] = value
            (path / "manifest.json").write_text(json.dumps(manifest))

        cases.append((f"manifest {key}={value!r}", build))
    for part in ("samples.chunks", "manifest.json"):
        for kind in SPECIALS:

            def build(path, part=part, kind=kind):
                copy(path)
                (path / part).unlink()
                place_special(path / part, kind)

            cases.append((f"{part} as {kind}", build))
    return cases


def model_dir_cases(base: Path, rng: random.Random, n_random: int):
    cases = []
    for part in ("weights.snnw", "model.json"):
        for name, build_file in file_cases(base / part, rng, n_random // 2):

            def build(path, part=part, build_file=build_file):
                shutil.copytree(base, path)
                (path / part).unlink()
                build_file(path / part)

            cases.append((f"{part} {name}", build))
    return cases


def file_as(base_key: str, n_random: int, filename: str | None = None):
    """Cases for a single-file input: the damaged file is ``case/<filename or the base's name>``."""

    def cases(bases, rng):
        base = bases[base_key]
        name = filename or base.name
        for label, build in file_cases(base, rng, n_random):
            yield label, (lambda case, build=build: (build(case / name), case / name)[1])

    return cases


def dataset_as(n_random: int):
    def cases(bases, rng):
        for label, build in dataset_cases(bases["dataset"], rng, n_random):
            yield label, (lambda case, build=build: (build(case / "flight"), case / "flight")[1])

    return cases


def model_as(n_random: int):
    def cases(bases, rng):
        yield from file_as("blob", n_random)(bases, rng)
        for label, build in model_dir_cases(bases["model"], rng, n_random):
            yield f"dir {label}", (lambda case, build=build: (build(case / "model"), case / "model")[1])

    return cases


def run_as(n_random: int):
    def cases(bases, rng):
        side = bases["run"].with_suffix(".json")
        for label, build in file_cases(bases["run"], rng, n_random):

            def make(case, build=build):
                build(case / "run_000.csv")
                shutil.copy(side, case / "run_000.json")
                return case / "run_000.csv"

            yield f"csv {label}", make
        for label, build in file_cases(side, rng, n_random // 2):

            def make(case, build=build):
                shutil.copy(bases["run"], case / "run_000.csv")
                build(case / "run_000.json")
                return case / "run_000.csv"

            yield f"json {label}", make

    return cases


# command: (input cases, argv from (input, out), which path may change: "out" or "input")
COMMANDS = {
    "import-usd": (file_as("log", 24), lambda i, o: ["import-usd", "--out", o, i], "out"),
    "dataset info": (dataset_as(12), lambda i, o: ["dataset", "info", i, "--recover"], None),
    "dataset verify": (dataset_as(12), lambda i, o: ["dataset", "verify", i], None),
    "dataset repair": (dataset_as(12), lambda i, o: ["dataset", "repair", i], "input"),
    "train --data": (
        file_as("log", 12),
        lambda i, o: ["train", "--data", i, "--out", o, "--epochs", "1", "--preset", "quick"],
        "out",
    ),
    "evaluate": (dataset_as(6), lambda i, o: ["evaluate", "--model", "pid", "--data", i], None),
    "export": (model_as(12), lambda i, o: ["export", i, "--out", o], "out"),
    "deck upload": (model_as(6), lambda i, o: ["deck", "upload", i, "--port", "/nonexistent"], None),
    "import-nir": (file_as("nir", 12), lambda i, o: ["import-nir", i, "--out", o], "out"),
    "import-tinysnn": (file_as("pt", 24), lambda i, o: ["import-tinysnn", i, "--out", o], "out"),
    "tinysnn: model": (
        file_as("pt", 6),
        lambda i, o: ["export", f"tinysnn:{i}", "--out", o],
        "out",
    ),
    "replay": (file_as("log", 12), lambda i, o: ["replay", "--model", "pid", "--log", i, "--out", o], "out"),
    "report": (run_as(16), lambda i, o: ["report", i], None),
}

IGNORED_STDERR = ("warning:", "skipped ")


def _error_lines(err: str) -> list[str]:
    lines = [line for line in err.splitlines() if line.strip()]
    lines = [line for line in lines if not line.startswith(IGNORED_STDERR)]
    return [line for line in lines if not (line.endswith("logs failed") and " of " in line)]


@pytest.mark.parametrize("command", list(COMMANDS))
def test_damaged_inputs_get_one_line_and_change_nothing_else(command, bases, tmp_path, capsys):
    make_cases, argv_of, may_change = COMMANDS[command]
    rng = random.Random(f"{SEED}:{command}")
    failures = []
    count = 0
    for k, (label, build) in enumerate(make_cases(bases, rng)):
        case = tmp_path / f"case{k:03d}"
        case.mkdir()
        target = build(case)
        out = case / ("out.bin" if command in ("export", "tinysnn: model") else "out")
        if command == "replay":
            out = case / "out.csv"
        skip = [out] + ([target] if may_change == "input" else [])
        before = tree_state(case, skip)
        result = run_cli(argv_of(target, out), CASE_TIMEOUT_S)
        count += 1
        problems = []
        if result.timed_out:
            problems.append("hang")
        elif result.exception is not None:
            problems.append(f"escaped {type(result.exception).__name__}: {result.exception}")
        elif result.code not in KNOWN_CODES:
            problems.append(f"exit code {result.code}")
        if "Traceback (most recent call last)" in result.err:
            problems.append("traceback on stderr")
        errors = _error_lines(result.err)
        if len(errors) > 1 or (result.code not in (0, None) and len(errors) != 1):
            problems.append(f"{len(errors)} error lines: {errors[:3]}")
        if tree_state(case, skip) != before:
            problems.append("changed files outside the output path")
        if problems:
            failures.append(f"{label}: {'; '.join(problems)}")
        shutil.rmtree(case, ignore_errors=True)
    COUNTS[command] = count
    with capsys.disabled():
        print(f"\n[cli fuzz] {command}: {count} damaged inputs, {len(failures)} failures")
    assert count >= 10
    assert not failures, "\n".join(failures)
