"""Property-based tests (hypothesis, the derandomised ``ci`` profile of conftest.py) of the sequence
validator and the YAML configs the flight commands read: sequences and log configurations.

- Total: whatever the data, parsing returns or raises UserFacingError with one line, never anything else.
- Sound: a sequence that is accepted has every number finite and in its stated range, and its whole
  planned path (the closed-form smoothstep, sampled finer than the validator does) inside the geofence
  less its margin, no faster than the stated speed.
- Complete for the fence: moving any one waypoint of an accepted sequence out of the fence gets that step
  (index and kind) named in the refusal.
- YAML: the file and the data parse alike; arbitrary text is refused in one line; a log configuration's
  ``optional`` is a YAML boolean or refused.
"""

from __future__ import annotations

import math

import yaml
from gs_core_fakes_path import FakeCrazyflie
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from groundstation.flight import safety
from groundstation.flight import sequence as seq
from groundstation.flight.runner import FlightRunner
from groundstation.flight.sequence import load_sequence, parse_sequence
from groundstation.telemetry.log_config import load_config, parse_config
from neurocf_common.errors import UserFacingError

GARBAGE = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.lists(st.integers(-3, 3), max_size=3),
)


def number(low: float, high: float, plausible: bool = False):
    """Numbers in [low, high]; unless ``plausible``, also out of it and sometimes not a number at all."""
    if plausible:
        return st.floats(min_value=low, max_value=high)
    span = high - low
    return st.one_of(
        st.floats(min_value=low, max_value=high),
        st.floats(min_value=low - span, max_value=high + span),
        st.integers(min_value=int(math.floor(low)), max_value=int(math.ceil(high))),
        GARBAGE,
    )


def maybe(strategy):
    """A value for an optional key: usually given, or left out (``...``)."""
    return st.one_of(st.just(...), strategy, strategy)


def step(plausible: bool):
    duration = number(2.0, 8.0, plausible) if plausible else number(0.2, 8.0)
    measure = st.booleans() if plausible else st.one_of(st.booleans(), GARBAGE)
    return st.one_of(
        st.fixed_dictionaries({"hold": number(0.1, 5.0, plausible)}),
        st.fixed_dictionaries(
            {
                "go_to": st.fixed_dictionaries(
                    {
                        "x": number(-1.2, 1.2, plausible),
                        "y": number(-1.2, 1.2, plausible),
                        "z": number(0.2, 1.8, plausible),
                        "duration": duration,
                    }
                ),
                "measure": maybe(measure),
            }
        ),
        st.fixed_dictionaries(
            {
                "land": st.fixed_dictionaries(
                    {"duration": duration, "height": maybe(number(0, 0.5, plausible))}
                )
            }
        ),
    )


def _drop_missing(value):
    if isinstance(value, dict):
        return {k: _drop_missing(v) for k, v in value.items() if v is not ...}
    if isinstance(value, list):
        return [_drop_missing(v) for v in value]
    return value


@st.composite
def sequences(draw, plausible: bool = False):
    """Sequence data shaped like the real thing: with ``plausible`` most are accepted, else most are not."""
    if plausible:
        low, high = number(-2.5, -0.2, True), number(0.2, 2.5, True)
        axis = st.tuples(low, high).map(list)
        z_axis = st.tuples(number(-0.5, 0.0, True), number(1.0, 3.0, True)).map(list)
        fence = maybe(st.fixed_dictionaries({"x": maybe(axis), "y": maybe(axis), "z": maybe(z_axis)}))
    else:
        axis = st.one_of(st.tuples(number(-3, 0.5), number(0, 3)).map(list), GARBAGE)
        fence = maybe(
            st.one_of(st.fixed_dictionaries({"x": maybe(axis), "y": maybe(axis), "z": maybe(axis)}), GARBAGE)
        )
    safety_data = maybe(
        st.fixed_dictionaries(
            {
                "geofence": fence,
                "battery_floor_v": maybe(number(3.0, 4.2, True) if plausible else number(2.5, 4.5)),
                "max_tilt_deg": maybe(number(5, 80, True) if plausible else number(0, 90)),
                "stop_below_m": maybe(number(0.02, 0.5, True) if plausible else number(0, 0.6)),
                "telemetry_timeout_s": maybe(number(0.1, 10, True) if plausible else number(0, 12)),
                "link_loss": maybe(
                    st.just("land") if plausible else st.sampled_from(["land", "stop", "hover"])
                ),
            }
        )
    )
    takeoff = st.fixed_dictionaries(
        {
            "takeoff": st.fixed_dictionaries(
                {
                    "height": number(0.2, 1.8, True) if plausible else number(0, 2.5),
                    "duration": number(2.0, 8.0, True) if plausible else number(0.2, 8),
                }
            )
        }
    )
    middle = draw(st.lists(step(plausible), max_size=4))
    last = draw(
        st.fixed_dictionaries(
            {
                "land": st.fixed_dictionaries(
                    {"duration": number(2.0, 8.0, True) if plausible else number(0.2, 8)}
                )
            }
        )
    )
    data = {
        "name": draw(st.just("p") if plausible else st.one_of(st.just("p"), GARBAGE)),
        "controller": draw(maybe(st.sampled_from(["pid", "snn"] if plausible else ["pid", "snn", "lqr"]))),
        "repetitions": draw(maybe(st.integers(1, 3) if plausible else number(0, 4))),
        "safety": draw(safety_data),
        "steps": [draw(takeoff), *middle, last] if plausible or draw(st.integers(0, 9)) else draw(GARBAGE),
    }
    return _drop_missing(data)


def _parse(data) -> seq.Sequence | str:
    try:
        return parse_sequence(data, "prop.yaml")
    except UserFacingError as exc:
        return str(exc)


def _in(value: float, bounds: tuple[float, float]) -> bool:
    return math.isfinite(value) and bounds[0] <= value <= bounds[1]


def _smoothstep(u: float) -> float:
    return 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7


def _assert_sound(sequence: seq.Sequence) -> None:
    limits = sequence.safety
    assert _in(limits.battery_floor_v, seq.BATTERY_FLOOR_V) and _in(limits.max_tilt_deg, seq.MAX_TILT_DEG)
    assert _in(limits.stop_below_m, seq.STOP_BELOW_M) and _in(
        limits.telemetry_timeout_s, seq.TELEMETRY_TIMEOUT_S
    )
    assert limits.link_loss == "land" and seq.REPETITIONS[0] <= sequence.repetitions <= seq.REPETITIONS[1]
    for low, high in limits.geofence.values():
        assert math.isfinite(low) and math.isfinite(high) and low < high
    position = (0.0, 0.0, 0.0)
    eps = 1e-9
    for s in sequence.steps:
        assert isinstance(s.measure, bool)
        if s.kind == "hold":
            assert _in(s.duration_s, seq.HOLD_S)
            continue
        assert _in(s.duration_s, seq.MOTION_DURATION_S)
        target = s.target if s.kind == "go_to" else (position[0], position[1], s.height_m)
        distance = math.dist(position, target)
        assert 35 / 16 * distance / s.duration_s <= safety.MAX_PLANNED_SPEED_M_S + 1e-6
        for i in range(401):  # 400 pieces of the closed form, finer than the validator's 20 ms
            u = i / 400
            point = [p + (q - p) * _smoothstep(u) for p, q in zip(position, target, strict=True)]
            for axis, value in zip("xyz", point, strict=True):
                low, high = safety.fence_bounds(limits, axis)
                assert low - eps <= value <= high + eps, (s, axis, value, (low, high))
        position = target


@given(st.one_of(sequences(), sequences(plausible=True)))
def test_parsing_is_total_and_an_accepted_sequence_is_sound(data):
    result = _parse(data)
    if isinstance(result, str):
        assert result and "\n" not in result and result.startswith("prop.yaml")
        return
    _assert_sound(result)


@given(sequences(plausible=True), st.data())
def test_a_waypoint_moved_out_of_the_fence_is_named(data, draw):
    result = _parse(data)
    assume(not isinstance(result, str))
    go_tos = [i for i, s in enumerate(result.steps) if s.kind == "go_to"]
    assume(go_tos)
    index = draw.draw(st.sampled_from(go_tos))
    axis = draw.draw(st.sampled_from("xyz"))
    low, high = result.safety.geofence[axis]
    beyond = draw.draw(st.floats(min_value=0.0, max_value=50.0))
    value = (
        high + beyond
        if axis == "z" or draw.draw(st.booleans())
        else low - safety.FENCE_MARGIN_M - beyond - 1e-6
    )
    moved = dict(data, steps=list(data["steps"]))
    moved["steps"][index] = {**data["steps"][index], "go_to": {**data["steps"][index]["go_to"], axis: value}}
    refusal = _parse(moved)
    assert isinstance(refusal, str)
    assert f"step {index + 1} (go_to)" in refusal or "planned speed" in refusal, refusal


@settings(max_examples=15)
@given(sequences(plausible=True))
def test_an_accepted_sequence_flown_never_commands_a_target_outside_the_fence(data):
    result = _parse(data)
    assume(not isinstance(result, str))
    fake = FakeCrazyflie()
    trace = FlightRunner(result, fake, fake, clock=fake).fly("pid")
    assert not trace.failed, trace.failure
    for name, _, goal, _ in fake.calls:
        if goal:
            assert safety.outside_fence(goal, result.safety) is None, (name, goal)


@given(st.one_of(sequences(), sequences(plausible=True)))
def test_the_yaml_file_and_its_data_parse_alike(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("yaml") / "prop.yaml"
    try:
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
    except (yaml.YAMLError, UnicodeEncodeError):
        assume(False)
    try:
        from_file = load_sequence(str(path))
    except UserFacingError as exc:
        from_file = str(exc).replace(str(path), "prop.yaml")
    from_data = _parse(yaml.safe_load(path.read_text(encoding="utf-8")))
    assert from_file == (
        from_data
        if isinstance(from_data, str)
        else from_data.__class__(**{**from_data.__dict__, "source": str(path)})
    )


@given(st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_any_file_as_a_sequence_is_parsed_or_refused_in_one_line(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("seq") / "any.yaml"
    if isinstance(content, str):
        try:
            path.write_text(content, encoding="utf-8")
        except UnicodeEncodeError:
            assume(False)
    else:
        path.write_bytes(content)
    try:
        _assert_sound(load_sequence(str(path)))
    except UserFacingError as exc:
        assert "\n" not in str(exc) and str(exc)


@st.composite
def log_configs(draw):
    variable = st.one_of(
        st.sampled_from(["stateEstimate.z", "gyro.x", "stabilizer.roll"]),
        st.fixed_dictionaries(
            {
                "name": st.one_of(st.sampled_from(["gyro.y", "snn_pid.rollrate_p"]), GARBAGE),
                "as": maybe(st.one_of(st.sampled_from(["FP16", "float", "uint8_t", "double"]), GARBAGE)),
                "optional": maybe(st.one_of(st.booleans(), st.sampled_from(["no", "yes", "false", 0, 1]))),
            }
        ),
        GARBAGE,
    )
    data = {
        "name": draw(st.one_of(st.just("c"), GARBAGE)),
        "period_ms": draw(st.one_of(st.sampled_from([10, 20, 15, 0, 2550, 2560]), GARBAGE)),
        "variables": draw(st.one_of(st.lists(variable, max_size=5), GARBAGE)),
    }
    return _drop_missing(data)


@given(log_configs())
def test_a_log_configuration_is_parsed_or_refused_and_optional_is_a_boolean(data):
    try:
        spec = parse_config(data, "log.yaml")
    except UserFacingError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("log.yaml")
        return
    assert spec.period_ms % 10 == 0 and 10 <= spec.period_ms <= 2550
    raw = [v for v in data["variables"] if isinstance(v, dict)]
    for item in raw:
        assert isinstance(item.get("optional", False), bool)
    assert all(isinstance(v.optional, bool) for v in spec.variables)


@given(log_configs())
def test_a_log_configuration_file_and_its_data_parse_alike(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("log") / "log.yaml"
    try:
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
    except (yaml.YAMLError, UnicodeEncodeError):
        assume(False)
    outcomes = []
    for parse in (lambda: load_config(path), lambda: parse_config(data, str(path))):
        try:
            outcomes.append(parse())
        except UserFacingError as exc:
            outcomes.append(str(exc))
    assert outcomes[0] == outcomes[1]
