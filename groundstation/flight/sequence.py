"""Flight sequences from YAML (``groundstation/presets/sequences/<name>.yaml``; docs/flight-tests.md).

A sequence is a list of steps flown by the high-level commander, repeated ``repetitions`` times::

    name: paper-step
    controller: snn            # snn | pid
    position_source: onboard   # onboard | mocap | csv | sim
    repetitions: 1
    safety: {geofence: {x: [-1.5, 1.5], y: [-1.5, 1.5], z: [-0.1, 2.0]}, battery_floor_v: 3.2,
             max_tilt_deg: 35, link_loss: land, stop_below_m: 0.15}
    steps:
      - {takeoff: {height: 1.0, duration: 2.0}}
      - {hold: 3.0}
      - {go_to: {x: 0.5, y: 0.0, z: 1.0, duration: 2.0}, measure: true}
      - {land: {duration: 2.0}}

Positions are absolute (metres, the world frame of the position source); durations are seconds. The
go_to marked ``measure`` is the step the metrics are computed on (the first go_to if none is marked).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from neurocf_common.errors import UserFacingError

CONTROLLERS = ("snn", "pid")
POSITION_SOURCES = ("onboard", "mocap", "csv", "sim")
LINK_LOSS_ACTIONS = ("land", "stop")


@dataclass(frozen=True)
class Step:
    kind: str  # takeoff, hold, go_to, land
    duration_s: float
    target: tuple[float, float, float] | None = None
    height_m: float | None = None
    measure: bool = False


@dataclass(frozen=True)
class SafetyLimits:
    geofence: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {"x": (-1.5, 1.5), "y": (-1.5, 1.5), "z": (-0.1, 2.0)}
    )
    battery_floor_v: float = 3.2
    max_tilt_deg: float = 35.0
    link_loss: str = "land"
    stop_below_m: float = 0.15
    # 1 s: cflib itself needs ~0.5 s to call a silent radio lost, and a busy ground station can stall
    # its log callbacks for half a second without the link being in danger.
    telemetry_timeout_s: float = 1.0


@dataclass(frozen=True)
class Sequence:
    name: str
    steps: tuple[Step, ...]
    controller: str = "snn"
    position_source: str = "onboard"
    repetitions: int = 1
    safety: SafetyLimits = field(default_factory=SafetyLimits)
    description: str = ""
    source: str = ""

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.steps)


def _number(value: object, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UserFacingError(f"{where} must be a number, found {value!r}")
    if positive and value <= 0:
        raise UserFacingError(f"{where} must be positive, found {value}")
    return float(value)


def _step(item: object, where: str) -> Step:
    if not isinstance(item, dict):
        raise UserFacingError(f"{where}: a step is a mapping such as {{hold: 2.0}}")
    kinds = [k for k in ("takeoff", "hold", "go_to", "land") if k in item]
    extra = set(item) - {"takeoff", "hold", "go_to", "land", "measure"}
    if len(kinds) != 1 or extra:
        raise UserFacingError(f"{where}: a step has exactly one of takeoff, hold, go_to, land (and measure)")
    kind = kinds[0]
    body = item[kind]
    if kind == "hold":
        return Step("hold", _number(body, f"{where}: hold", positive=True))
    if not isinstance(body, dict):
        raise UserFacingError(f"{where}: {kind} takes a mapping of its arguments")
    duration = _number(body.get("duration"), f"{where}: {kind}.duration", positive=True)
    if kind == "takeoff":
        return Step(
            "takeoff", duration, height_m=_number(body.get("height"), f"{where}: takeoff.height", True)
        )
    if kind == "land":
        return Step("land", duration, height_m=_number(body.get("height", 0.0), f"{where}: land.height"))
    target = tuple(_number(body.get(a), f"{where}: go_to.{a}") for a in "xyz")
    return Step("go_to", duration, target=target, measure=bool(item.get("measure", False)))


def _safety(data: object, where: str) -> SafetyLimits:
    if data is None:
        return SafetyLimits()
    if not isinstance(data, dict):
        raise UserFacingError(f"{where}: safety must be a mapping")
    defaults = SafetyLimits()
    known = {
        "geofence",
        "battery_floor_v",
        "max_tilt_deg",
        "link_loss",
        "stop_below_m",
        "telemetry_timeout_s",
    }
    if set(data) - known:
        raise UserFacingError(f"{where}: unknown safety keys {', '.join(sorted(set(data) - known))}")
    fence = dict(defaults.geofence)
    for axis, bounds in (data.get("geofence") or {}).items():
        if axis not in fence or not isinstance(bounds, list) or len(bounds) != 2 or bounds[0] >= bounds[1]:
            raise UserFacingError(f"{where}: geofence.{axis} must be [low, high] with axis x, y or z")
        fence[axis] = (_number(bounds[0], f"{where}: geofence"), _number(bounds[1], f"{where}: geofence"))
    action = data.get("link_loss", defaults.link_loss)
    if action not in LINK_LOSS_ACTIONS:
        raise UserFacingError(f"{where}: link_loss must be one of {', '.join(LINK_LOSS_ACTIONS)}")

    def value(key: str) -> float:
        return _number(data.get(key, getattr(defaults, key)), f"{where}: safety.{key}")

    return SafetyLimits(
        fence,
        value("battery_floor_v"),
        value("max_tilt_deg"),
        action,
        value("stop_below_m"),
        value("telemetry_timeout_s"),
    )


def parse_sequence(data: object, source: str) -> Sequence:
    if not isinstance(data, dict):
        raise UserFacingError(f"{source}: a sequence is a mapping with name and steps")
    known = {"name", "description", "controller", "position_source", "repetitions", "safety", "steps"}
    if set(data) - known:
        raise UserFacingError(f"{source}: unknown keys {', '.join(sorted(set(data) - known))}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise UserFacingError(f"{source}: 'name' must be a non-empty string")
    controller = data.get("controller", "snn")
    if controller not in CONTROLLERS:
        raise UserFacingError(f"{source}: controller must be one of {', '.join(CONTROLLERS)}")
    position = data.get("position_source", "onboard")
    if position not in POSITION_SOURCES:
        raise UserFacingError(f"{source}: position_source must be one of {', '.join(POSITION_SOURCES)}")
    repetitions = data.get("repetitions", 1)
    if not isinstance(repetitions, int) or isinstance(repetitions, bool) or repetitions < 1:
        raise UserFacingError(f"{source}: repetitions must be a positive integer")
    raw = data.get("steps")
    if not isinstance(raw, list) or not raw:
        raise UserFacingError(f"{source}: 'steps' must be a non-empty list")
    steps = tuple(_step(item, f"{source} step {i}") for i, item in enumerate(raw, start=1))
    if steps[0].kind != "takeoff":
        raise UserFacingError(f"{source}: the first step must be a takeoff")
    if steps[-1].kind != "land":
        raise UserFacingError(f"{source}: the last step must be a land")
    return Sequence(
        name,
        steps,
        controller,
        position,
        repetitions,
        _safety(data.get("safety"), source),
        str(data.get("description", "")).strip(),
        source,
    )


def sequence_names() -> list[str]:
    folder = resources.files("groundstation.presets") / "sequences"
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_sequence(name_or_path: str) -> Sequence:
    """A preset by name (``paper-step``) or a YAML file by path."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise UserFacingError(f"cannot read sequence {path}: {exc.strerror}") from exc
        source = str(path)
    else:
        resource = resources.files("groundstation.presets") / "sequences" / f"{name_or_path}.yaml"
        if not resource.is_file():
            raise UserFacingError(
                f"no sequence preset {name_or_path!r}; presets: {', '.join(sequence_names())}"
            )
        text, source = resource.read_text(encoding="utf-8"), f"preset {name_or_path}"
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserFacingError(f"{source} is not valid YAML: {exc}") from exc
    return parse_sequence(data, source)
