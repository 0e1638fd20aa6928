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

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from groundstation.flight.safety import check_sequence
from neurocf_common.errors import UserFacingError

CONTROLLERS = ("snn", "pid")
POSITION_SOURCES = ("onboard", "mocap", "csv", "sim")
# 'stop' (cut the motors on a lost link) is no longer offered: the ground station never cuts in the air
# unless the operator asks twice (docs/flight-tests.md, "Emergency landing")
LINK_LOSS_ACTIONS = ("land",)

# The stated ranges (closed intervals) a sequence's numbers must lie in; docs/flight-tests.md lists them.
MOTION_DURATION_S = (0.5, 60.0)  # takeoff, go_to, land: shorter is violent, longer is a typo
HOLD_S = (0.01, 600.0)
TAKEOFF_HEIGHT_M = (0.1, 10.0)  # and inside the geofence with its margin (safety.check_plan)
LAND_HEIGHT_M = (0.0, 10.0)
BATTERY_FLOOR_V = (3.0, 4.2)  # a 1S LiPo: 3.0 V is the firmware's critical level, 4.2 V full
MAX_TILT_DEG = (5.0, 80.0)
STOP_BELOW_M = (0.02, 0.5)
TELEMETRY_TIMEOUT_S = (0.1, 10.0)
REPETITIONS = (1, 100)
FENCE_LIMIT_M = 100.0  # every geofence bound within +-100 m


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


def _number(value: object, where: str, bounds: tuple[float, float] | None = None) -> float:
    """A finite number (YAML int or float, not a bool or a string), within ``bounds`` when given."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UserFacingError(f"{where} must be a number, found {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise UserFacingError(f"{where} must be a finite number, found {value}")
    if bounds is not None and not bounds[0] <= number <= bounds[1]:
        raise UserFacingError(f"{where} must lie in [{bounds[0]:g}, {bounds[1]:g}], found {value:g}")
    return number


def _boolean(value: object, where: str) -> bool:
    """A YAML boolean (true/false); a string such as "no" is refused rather than read as true."""
    if not isinstance(value, bool):
        raise UserFacingError(f"{where} must be true or false (a YAML boolean), found {value!r}")
    return value


def _step(item: object, where: str) -> Step:
    if not isinstance(item, dict):
        raise UserFacingError(f"{where}: a step is a mapping such as {{hold: 2.0}}")
    kinds = [k for k in ("takeoff", "hold", "go_to", "land") if k in item]
    extra = set(item) - {"takeoff", "hold", "go_to", "land", "measure"}
    if len(kinds) != 1 or extra:
        raise UserFacingError(f"{where}: a step has exactly one of takeoff, hold, go_to, land (and measure)")
    kind = kinds[0]
    where = f"{where} ({kind})"
    body = item[kind]
    if "measure" in item and kind != "go_to":
        raise UserFacingError(f"{where}: only a go_to can be measured")
    if kind == "hold":
        return Step("hold", _number(body, f"{where}: hold", HOLD_S))
    if not isinstance(body, dict):
        raise UserFacingError(f"{where}: {kind} takes a mapping of its arguments")
    allowed = {
        "takeoff": {"height", "duration"},
        "land": {"height", "duration"},
        "go_to": {*"xyz", "duration"},
    }
    if set(body) - allowed[kind]:
        unknown = ", ".join(sorted(map(str, set(body) - allowed[kind])))
        raise UserFacingError(f"{where}: unknown {kind} arguments {unknown}")
    duration = _number(body.get("duration"), f"{where}: {kind}.duration", MOTION_DURATION_S)
    if kind == "takeoff":
        return Step(
            "takeoff",
            duration,
            height_m=_number(body.get("height"), f"{where}: takeoff.height", TAKEOFF_HEIGHT_M),
        )
    if kind == "land":
        height = _number(body.get("height", 0.0), f"{where}: land.height", LAND_HEIGHT_M)
        return Step("land", duration, height_m=height)
    target = tuple(_number(body.get(a), f"{where}: go_to.{a}") for a in "xyz")
    measure = _boolean(item.get("measure", False), f"{where}: measure")
    return Step("go_to", duration, target=target, measure=measure)


def _geofence(
    data: object, where: str, default: dict[str, tuple[float, float]]
) -> dict[str, tuple[float, float]]:
    if data is None:
        return dict(default)
    if not isinstance(data, dict):
        raise UserFacingError(
            f"{where}: safety.geofence must be a mapping such as {{x: [-1.5, 1.5]}}, found {data!r}"
        )
    fence = dict(default)
    for axis, bounds in data.items():
        if axis not in fence:
            raise UserFacingError(f"{where}: safety.geofence has axes x, y and z, not {axis!r}")
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise UserFacingError(f"{where}: safety.geofence.{axis} must be [low, high], found {bounds!r}")
        limit = (-FENCE_LIMIT_M, FENCE_LIMIT_M)
        low = _number(bounds[0], f"{where}: safety.geofence.{axis} low", limit)
        high = _number(bounds[1], f"{where}: safety.geofence.{axis} high", limit)
        if not low < high:
            raise UserFacingError(
                f"{where}: safety.geofence.{axis} must be [low, high] with low < high, found {bounds}"
            )
        fence[axis] = (low, high)
    return fence


def _safety(data: object, where: str) -> SafetyLimits:
    if data is None:
        return SafetyLimits()
    if not isinstance(data, dict):
        raise UserFacingError(f"{where}: safety must be a mapping")
    defaults = SafetyLimits()
    ranges = {
        "battery_floor_v": BATTERY_FLOOR_V,
        "max_tilt_deg": MAX_TILT_DEG,
        "stop_below_m": STOP_BELOW_M,
        "telemetry_timeout_s": TELEMETRY_TIMEOUT_S,
    }
    known = {"geofence", "link_loss", *ranges}
    if set(data) - known:
        raise UserFacingError(
            f"{where}: unknown safety keys {', '.join(sorted(map(str, set(data) - known)))}"
        )
    fence = _geofence(data.get("geofence"), where, defaults.geofence)
    action = data.get("link_loss", defaults.link_loss)
    if action not in LINK_LOSS_ACTIONS:
        raise UserFacingError(
            f"{where}: safety.link_loss must be land (found {action!r}): the ground station never cuts the"
            " motors in the air on its own (docs/flight-tests.md)"
        )

    def value(key: str) -> float:
        return _number(data.get(key, getattr(defaults, key)), f"{where}: safety.{key}", ranges[key])

    return SafetyLimits(
        fence,
        value("battery_floor_v"),
        value("max_tilt_deg"),
        action,
        value("stop_below_m"),
        value("telemetry_timeout_s"),
    )


def parse_sequence(data: object, source: str) -> Sequence:
    """A sequence from parsed YAML, checked in full (``safety.check_sequence``): every number finite and in
    its range, and every target and the planner's whole path inside the geofence with its margin. Raises
    ``UserFacingError`` naming the step and the bound."""
    if not isinstance(data, dict):
        raise UserFacingError(f"{source}: a sequence is a mapping with name and steps")
    known = {"name", "description", "controller", "position_source", "repetitions", "safety", "steps"}
    if set(data) - known:
        raise UserFacingError(f"{source}: unknown keys {', '.join(sorted(map(str, set(data) - known)))}")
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
    if (
        not isinstance(repetitions, int)
        or isinstance(repetitions, bool)
        or not REPETITIONS[0] <= repetitions <= REPETITIONS[1]
    ):
        raise UserFacingError(
            f"{source}: repetitions must be a whole number in [{REPETITIONS[0]}, {REPETITIONS[1]}],"
            f" found {repetitions!r}"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise UserFacingError(f"{source}: description must be text")
    raw = data.get("steps")
    if not isinstance(raw, list) or not raw:
        raise UserFacingError(f"{source}: 'steps' must be a non-empty list")
    steps = tuple(_step(item, f"{source} step {i}") for i, item in enumerate(raw, start=1))
    if steps[0].kind != "takeoff":
        raise UserFacingError(f"{source}: the first step must be a takeoff")
    if steps[-1].kind != "land":
        raise UserFacingError(f"{source}: the last step must be a land")
    if any(s.kind == "takeoff" for s in steps[1:]):
        raise UserFacingError(f"{source}: a sequence has one takeoff, its first step")
    limits = _safety(data.get("safety"), source)
    if steps[-1].height_m >= limits.stop_below_m:
        raise UserFacingError(
            f"{source} step {len(steps)} (land): the last landing must end on the floor, below"
            f" stop_below_m = {limits.stop_below_m:g} m (the motors are cut only there), not at"
            f" {steps[-1].height_m:g} m"
        )
    sequence = Sequence(
        name,
        steps,
        controller,
        position,
        repetitions,
        limits,
        description.strip(),
        source,
    )
    check_sequence(sequence)
    return sequence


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
        except UnicodeDecodeError as exc:
            raise UserFacingError(
                f"{path}: a sequence is UTF-8 text, and this is not ({exc.reason})"
            ) from exc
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
        raise UserFacingError(f"{source} is not valid YAML: {' '.join(str(exc).split())}") from exc
    return parse_sequence(data, source)
