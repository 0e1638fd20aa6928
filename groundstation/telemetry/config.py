"""Log configurations from YAML, checked against the TOC and split into blocks cflib can run.

YAML (``groundstation/presets/logs/<name>.yaml``; format in docs/telemetry.md)::

    name: flight
    period_ms: 10            # 10 ms steps, 10 ms (100 Hz) at the fastest
    variables:
      - stateEstimate.x      # fetched as stored
      - {name: gyro.x, as: FP16}
      - {name: snn_pid.rollrate_p, optional: true}   # dropped with a note when the TOC lacks it

Splitting: a log block carries at most ``MAX_BLOCK_BYTES`` (26) bytes of values (a CRTP packet of 30
minus the block id and the 3-byte timestamp). Variables keep their order and fill blocks first-fit:
block k takes variables until the next would pass 26 bytes. At most ``MAX_BLOCKS`` (16) blocks and
``MAX_VARIABLES`` (128) variables exist on the Crazyflie at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from groundstation.telemetry.toc import TYPE_SIZES, LogToc
from neurocf_common.errors import UserFacingError

MAX_BLOCK_BYTES = 26
MAX_BLOCKS = 16
MAX_VARIABLES = 128
PERIOD_STEP_MS = 10
MAX_PERIOD_MS = 2550  # cflib sends period / 10 in one byte


@dataclass(frozen=True)
class LogVariable:
    name: str
    fetch_as: str | None = None
    optional: bool = False


@dataclass(frozen=True)
class LogConfigSpec:
    name: str
    period_ms: int
    variables: tuple[LogVariable, ...]
    source: str = ""


@dataclass(frozen=True)
class BlockPlan:
    """One cflib LogConfig: a name, a period and (full name, fetch type) pairs within 26 bytes."""

    name: str
    period_ms: int
    variables: tuple[tuple[str, str], ...]

    @property
    def size(self) -> int:
        return sum(TYPE_SIZES[t] for _, t in self.variables)


@dataclass(frozen=True)
class ResolvedConfig:
    spec: LogConfigSpec
    blocks: tuple[BlockPlan, ...]
    notes: tuple[str, ...] = field(default=())


def parse_config(data: object, source: str) -> LogConfigSpec:
    """A LogConfigSpec from YAML data already loaded; ``source`` names the file in errors."""
    if not isinstance(data, dict):
        raise UserFacingError(f"{source}: a log configuration is a mapping with name, period_ms, variables")
    unknown = set(data) - {"name", "period_ms", "variables", "description"}
    if unknown:
        raise UserFacingError(f"{source}: unknown keys {', '.join(sorted(unknown))}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise UserFacingError(f"{source}: 'name' must be a non-empty string")
    period = data.get("period_ms")
    if not isinstance(period, int) or isinstance(period, bool):
        raise UserFacingError(f"{source}: 'period_ms' must be an integer number of milliseconds")
    if period % PERIOD_STEP_MS or not PERIOD_STEP_MS <= period <= MAX_PERIOD_MS:
        raise UserFacingError(
            f"{source}: period_ms {period} is not possible; the Crazyflie logs in {PERIOD_STEP_MS} ms steps"
            f" from {PERIOD_STEP_MS} ms (100 Hz) to {MAX_PERIOD_MS} ms"
        )
    raw = data.get("variables")
    if not isinstance(raw, list) or not raw:
        raise UserFacingError(f"{source}: 'variables' must be a non-empty list")
    variables = []
    for i, item in enumerate(raw, start=1):
        if isinstance(item, str):
            variables.append(LogVariable(item))
        elif isinstance(item, dict) and isinstance(item.get("name"), str):
            extra = set(item) - {"name", "as", "optional"}
            if extra:
                raise UserFacingError(f"{source}: variable {i} has unknown keys {', '.join(sorted(extra))}")
            fetch = item.get("as")
            if fetch is not None and fetch not in TYPE_SIZES:
                raise UserFacingError(
                    f"{source}: variable {item['name']}: 'as: {fetch}' is not one of {', '.join(TYPE_SIZES)}"
                )
            optional = item.get("optional", False)
            if not isinstance(optional, bool):  # a string such as "no" is not taken for true
                raise UserFacingError(
                    f"{source}: variable {item['name']}: optional must be true or false, found {optional!r}"
                )
            variables.append(LogVariable(item["name"], fetch, optional))
        else:
            raise UserFacingError(f"{source}: variable {i} must be 'group.name' or a mapping with 'name'")
    names = [v.name for v in variables]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise UserFacingError(f"{source}: listed more than once: {', '.join(duplicates)}")
    return LogConfigSpec(name, period, tuple(variables), source)


def load_config(path: Path) -> LogConfigSpec:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserFacingError(f"cannot read log configuration {path}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise UserFacingError(f"{path} is not valid YAML: {exc}") from exc
    return parse_config(data, str(path))


def preset_names() -> list[str]:
    folder = resources.files("groundstation.presets") / "logs"
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_preset(name_or_path: str) -> LogConfigSpec:
    """A preset by name (``flight``) or a YAML file by path."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return load_config(path)
    resource = resources.files("groundstation.presets") / "logs" / f"{name_or_path}.yaml"
    if not resource.is_file():
        raise UserFacingError(
            f"no log configuration preset {name_or_path!r}; presets: {', '.join(preset_names())}"
        )
    return parse_config(yaml.safe_load(resource.read_text(encoding="utf-8")), f"preset {name_or_path}")


def resolve(spec: LogConfigSpec, toc: LogToc) -> ResolvedConfig:
    """Check every variable against ``toc`` and split them into blocks (see the module docstring)."""
    notes = []
    typed: list[tuple[str, str]] = []
    for variable in spec.variables:
        if variable.name not in toc:
            if variable.optional:
                notes.append(f"{variable.name} is not in {toc.source}; not logged")
                continue
            close = toc.close_names(variable.name)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise UserFacingError(f"{spec.source}: {variable.name} is not in {toc.source}{hint}")
        typed.append((variable.name, variable.fetch_as or toc.types[variable.name]))
    if len(typed) > MAX_VARIABLES:
        raise UserFacingError(
            f"{spec.source}: {len(typed)} variables; the Crazyflie logs {MAX_VARIABLES} at most"
        )
    blocks: list[list[tuple[str, str]]] = []
    used = MAX_BLOCK_BYTES + 1
    for name, fetch in typed:
        size = TYPE_SIZES[fetch]
        if used + size > MAX_BLOCK_BYTES:
            blocks.append([])
            used = 0
        blocks[-1].append((name, fetch))
        used += size
    if len(blocks) > MAX_BLOCKS:
        raise UserFacingError(
            f"{spec.source}: needs {len(blocks)} log blocks; the Crazyflie has {MAX_BLOCKS}"
        )
    plans = tuple(
        BlockPlan(f"{spec.name}-{i}" if len(blocks) > 1 else spec.name, spec.period_ms, tuple(b))
        for i, b in enumerate(blocks)
    )
    return ResolvedConfig(spec, plans, tuple(notes))
