"""The Teensy stand-in headers declare nothing the real headers do not, and nothing with another signature.

``deck_firmware/teensy/standins/*.h`` let ``make teensy-check`` compile the board file without the
Teensyduino core. Each declaration in them must be in ``real_signatures.txt`` (the facts read from the
real headers, with their commits), for the same stand-in header and scope, with the same signature. The
parser below reads the stand-ins' deliberately plain style: one declaration per statement, no macros
other than ``#define NAME value``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from neurocf_common.paths import REPO_ROOT

STANDINS = REPO_ROOT / "deck_firmware" / "teensy" / "standins"
FACTS = STANDINS / "real_signatures.txt"
REGISTER_PLUMBING = re.compile(r"^extern volatile (\w+) (\w+)_reg$")


@dataclass(frozen=True)
class Decl:
    header: str
    scope: str  # "-" at file scope
    name: str
    signature: str


def _strip_attributes(text: str) -> str:
    out, i = [], 0
    while i < len(text):
        if text.startswith("__attribute__", i):
            j = text.index("(", i)
            depth = 0
            while True:
                depth += {"(": 1, ")": -1}.get(text[j], 0)
                j += 1
                if depth == 0:
                    break
            i = j
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def normalize(sig: str) -> str:
    """The comparable form: attributes, inline bodies, storage words and spacing do not count."""
    s = re.sub(r"\s+", " ", sig).strip()
    if s.startswith("#define"):
        return s
    s = _strip_attributes(s)
    s = re.sub(r"\{[^{}]*\}", "", s)  # inline bodies (one level; the real ones in the list are short)
    s = re.sub(r"\b(static inline|inline|override)\b", "", s)
    s = s.strip().rstrip(";").strip()
    s = re.sub(r"\s+", " ", s)
    return re.sub(r"\s*([(),*&<>=:\[\]])\s*", r"\1", s).strip()


def declaration_name(text: str) -> str:
    if m := re.search(r"\(\s*\*\s*(\w+)\s*\)", text):  # function pointer member
        return m.group(1)
    if m := re.search(r"\boperator\s+(\w+)", text):
        return f"operator {m.group(1)}"
    if m := re.match(r"(?:typedef\s+)?(?:template\s*<[^>]*>\s*)?(?:class|struct|enum)\s+(\w+)", text):
        return m.group(1)
    if m := re.match(r"using\s+(\w+)", text):
        return m.group(1)
    head = text.split("(")[0] if "(" in text and not text.startswith("typedef") else text
    head = head.split("=")[0]
    return re.findall(r"[~\w]+", head)[-1]


def parse_standin(path: Path) -> list[Decl]:
    """Every declaration of one stand-in header, with its scope."""
    header = path.name
    text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    decls: list[Decl] = []
    body_lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#define"):
            name = stripped.split()[1].split("(")[0]
            if not name.startswith("DECK_STANDIN_"):
                decls.append(Decl(header, "-", name, stripped))
        elif stripped.startswith("#"):
            continue
        else:
            body_lines.append(line)
    body = "\n".join(body_lines)
    scopes: list[tuple[str, str]] = []  # (name, kind)
    acc, i = "", 0
    while i < len(body):
        c = body[i]
        if c == "{":
            head = re.sub(r"\b(public|private|protected)\s*:", "", acc).strip()
            head = re.sub(r"\s+", " ", head)
            m = re.match(r"(?:typedef\s+)?(?:template\s*<[^>]*>\s*)?(class|struct|enum)\s+(\w+)", head)
            if m:
                decls.append(Decl(header, scopes[-1][0] if scopes else "-", m.group(2), head))
                scopes.append((m.group(2), m.group(1)))
                acc = ""
                i += 1
                continue
            depth, j = 0, i  # an inline body: keep it with the declaration
            while True:
                depth += {"{": 1, "}": -1}.get(body[j], 0)
                j += 1
                if depth == 0:
                    break
            _emit(decls, header, scopes, acc + body[i:j])
            acc = ""
            i = j
            if body[i:].lstrip().startswith(";"):
                i = body.index(";", i) + 1
            continue
        if c == "}":
            if acc.strip():
                _emit(decls, header, scopes, acc)
            acc = ""
            scopes.pop()
            j = body.index(";", i)  # "};" or "} typedef_name;"
            i = j + 1
            continue
        if c == ";" or (c == "," and scopes and scopes[-1][1] == "enum"):
            _emit(decls, header, scopes, acc + c)
            acc = ""
            i += 1
            continue
        acc += c
        i += 1
    return decls


def _emit(decls: list[Decl], header: str, scopes: list[tuple[str, str]], text: str) -> None:
    text = re.sub(r"\b(public|private|protected)\s*:", "", text)
    text = re.sub(r"\s+", " ", text).strip()
    if text in ("", ";", ","):
        return
    scope = scopes[-1][0] if scopes else "-"
    if m := re.match(r"extern volatile (\w+) (.*);", text):  # register plumbing, possibly several names
        for var in m.group(2).split(","):
            decls.append(Decl(header, scope, var.strip(), f"extern volatile {m.group(1)} {var.strip()}"))
        return
    decls.append(Decl(header, scope, declaration_name(text), text))


def load_facts(path: Path = FACTS) -> dict[tuple[str, str, str], list[str]]:
    facts: dict[tuple[str, str, str], list[str]] = {}
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        header, scope, name, signature, _source = line.split("\t")
        facts.setdefault((header, scope, name), []).append(signature)
    return facts


def mismatches(decls: list[Decl], facts: dict[tuple[str, str, str], list[str]]) -> list[str]:
    """One line per stand-in declaration that the real headers do not have as written."""
    out = []
    for d in decls:
        if m := REGISTER_PLUMBING.match(d.signature):
            real = facts.get((d.header, d.scope, m.group(2)), [])
            if not any(r.startswith(f"register {m.group(1)} ") for r in real):
                out.append(f"{d.header}: {m.group(2)} is not a {m.group(1)} register of the real header")
            continue
        real = facts.get((d.header, d.scope, d.name))
        if d.signature.startswith("#define") and d.signature.split()[-1] == f"{d.name}_reg":
            if not real or not real[0].startswith("register "):
                out.append(f"{d.header}: {d.name} is no register macro of the real header")
            continue
        if real is None:
            out.append(f"{d.header}: {d.scope}::{d.name} is not declared by the real header ({d.signature})")
        elif normalize(d.signature) not in {normalize(r) for r in real}:
            out.append(f"{d.header}: {d.scope}::{d.name} is '{d.signature}', the real header has {real}")
    return out


def all_standin_decls() -> list[Decl]:
    return [d for path in sorted(STANDINS.glob("*.h")) for d in parse_standin(path)]


def test_every_standin_header_is_named_as_the_real_one():
    assert sorted(p.name for p in STANDINS.glob("*.h")) == ["Arduino.h", "LittleFS.h", "Watchdog_t4.h"]
    assert {line.split("\t")[0] for line in FACTS.read_text().splitlines() if line and line[0] != "#"} == {
        "Arduino.h", "LittleFS.h", "Watchdog_t4.h",
    }  # fmt: skip


def test_standins_declare_only_real_declarations_with_real_signatures():
    decls = all_standin_decls()
    assert len(decls) > 60  # the parser saw the stand-ins' declarations, not an empty list
    assert mismatches(decls, load_facts()) == []


@pytest.mark.parametrize(
    ("header", "find", "replace", "expected"),
    [
        # the bug the stand-ins once hid: File::read returned int in the stand-in, size_t in the core
        ("LittleFS.h", "size_t read(void *buf, size_t nbyte);", "int read(void *buf, size_t nbyte);",
         "File::read"),
        # a declaration the real library does not have
        ("Watchdog_t4.h", "void feed();", "void feed();\n  void kick();", "WDT_T4::kick is not declared"),
        # the old stand-in's float timeout; the real field is a double
        ("Watchdog_t4.h", "double timeout = 10;", "float timeout = 10;", "WDT_timings_t::timeout"),
        # removing one is fine; a member moved to the wrong class is not
        ("Arduino.h", "  void end();\n", "", None),
        ("LittleFS.h", "bool begin(uint32_t size);",
         "bool begin(uint32_t size);\n  bool exists(const char *p);",
         "LittleFS_Program::exists is not declared"),
        # a register of the wrong width
        ("Arduino.h", "extern volatile uint16_t WDOG1_WCR_reg;", "extern volatile uint32_t WDOG1_WCR_reg;",
         "WDOG1_WCR is not a uint32_t register"),
    ],
)  # fmt: skip
def test_a_changed_standin_is_caught(tmp_path, header, find, replace, expected):
    text = (STANDINS / header).read_text()
    assert find in text
    changed = tmp_path / header
    changed.write_text(text.replace(find, replace, 1))
    decls = [d for d in all_standin_decls() if d.header != header] + parse_standin(changed)
    found = mismatches(decls, load_facts())
    if expected is None:  # removing a real declaration is allowed: the compile check catches a missing one
        assert found == []
    else:
        assert any(expected in line for line in found), found


def test_a_fact_with_another_signature_is_caught(tmp_path):
    facts = FACTS.read_text().replace("bool seek(uint64_t pos, int mode) { }", "bool seek(uint64_t pos) { }")
    (tmp_path / "facts.txt").write_text(facts)
    found = mismatches(all_standin_decls(), load_facts(tmp_path / "facts.txt"))
    assert any("File::seek" in line for line in found), found
