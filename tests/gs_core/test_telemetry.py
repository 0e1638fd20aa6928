"""Log configurations: TOC caches, validation with suggestions, block splitting, timestamps, merging."""

from __future__ import annotations

import json
import math

import pytest

from groundstation.crazyflie.events import EventBus, LogData
from groundstation.telemetry.log_config import (
    MAX_BLOCK_BYTES,
    load_config,
    load_preset,
    parse_config,
    preset_names,
    resolve,
)
from groundstation.telemetry.session import WRAP_MS, BlockCounters, LogSession, SampleMerger, unwrap
from groundstation.telemetry.toc import LogToc, toc_from_cache
from neurocf_common.errors import UserFacingError


def _cache_file(tmp_path, groups):
    """A TOC cache in cflib's format: {group: {name: LogTocElement fields}}."""
    data, ident = {}, 0
    for group, names in groups.items():
        data[group] = {}
        for name, ctype in names.items():
            data[group][name] = {
                "__class__": "LogTocElement",
                "ident": ident,
                "group": group,
                "name": name,
                "ctype": ctype,
                "pytype": "<f",
                "access": 0,
            }
            ident += 1
    path = tmp_path / "ABCDEF01.json"
    path.write_text(json.dumps(data))
    return path


@pytest.fixture
def small_toc(tmp_path):
    return toc_from_cache(
        _cache_file(
            tmp_path,
            {
                "stateEstimate": {"x": "float", "y": "float", "z": "float"},
                "gyro": {"x": "float", "y": "float", "z": "float", "xRaw": "int16_t"},
                "pm": {"vbat": "float", "state": "int8_t"},
                "motor": {"m1": "uint32_t", "m2": "uint32_t", "m3": "uint32_t", "m4": "uint32_t"},
            },
        )
    )


def test_the_flown_toc_cache_validates_the_flight_preset(shared_data):
    toc = toc_from_cache(shared_data / "crazyflie-suite" / "toc_cache" / "91B1FCA8.json")
    assert len(toc.types) == 498 and toc.types["snn_pid.rollrate_p"] == "float"
    resolved = resolve(load_preset("flight"), toc)
    # the flown firmware has every variable, the controller terms included, but not the patch's snn_link
    assert [note.split()[0] for note in resolved.notes] == ["snn_link.active", "snn_link.status"]
    assert [b.size for b in resolved.blocks] == [24, 24, 24, 24]
    assert resolved.blocks[0].variables[0] == ("ctrltarget.x", "float")
    with pytest.raises(UserFacingError, match=r"stateEstimate\.xx is not in .*did you mean stateEstimate\.x"):
        resolve(
            parse_config({"name": "t", "period_ms": 10, "variables": ["stateEstimate.xx"]}, "t.yaml"), toc
        )


def test_unknown_variables_are_named_with_suggestions(small_toc):
    spec = parse_config({"name": "t", "period_ms": 10, "variables": ["gyro.x", "pm.vbatt"]}, "mine.yaml")
    with pytest.raises(UserFacingError) as error:
        resolve(spec, small_toc)
    assert "mine.yaml: pm.vbatt is not in" in str(error.value) and "pm.vbat" in str(error.value)
    with pytest.raises(UserFacingError, match="did you mean .*gyro.x"):
        resolve(parse_config({"name": "t", "period_ms": 10, "variables": ["acc.x"]}, "m.yaml"), small_toc)
    optional = parse_config(
        {"name": "t", "period_ms": 10, "variables": ["gyro.x", {"name": "snn.p", "optional": True}]}, "m.yaml"
    )
    resolved = resolve(optional, small_toc)
    assert len(resolved.notes) == 1 and "snn.p" in resolved.notes[0]


def test_blocks_are_split_within_26_bytes_in_order(small_toc):
    names = [
        "motor.m1",
        "motor.m2",
        "motor.m3",
        "motor.m4",
        "stateEstimate.x",
        "stateEstimate.y",
        "stateEstimate.z",
        "gyro.xRaw",
        "pm.state",
        "gyro.x",
        {"name": "gyro.y", "as": "FP16"},
    ]
    resolved = resolve(
        parse_config({"name": "mix", "period_ms": 20, "variables": names}, "m.yaml"), small_toc
    )
    sizes = [b.size for b in resolved.blocks]
    assert all(size <= MAX_BLOCK_BYTES for size in sizes)
    assert sizes == [24, 13] and [b.name for b in resolved.blocks] == ["mix-0", "mix-1"]
    flat = [name for block in resolved.blocks for name, _ in block.variables]
    assert flat == [n if isinstance(n, str) else n["name"] for n in names]
    assert resolved.blocks[1].variables[-1] == ("gyro.y", "FP16")
    assert all(b.period_ms == 20 for b in resolved.blocks)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"name": "t", "period_ms": 15, "variables": ["gyro.x"]}, "10 ms steps"),
        ({"name": "t", "period_ms": 5, "variables": ["gyro.x"]}, "100 Hz"),
        ({"name": "t", "period_ms": 10, "variables": []}, "non-empty list"),
        ({"name": "t", "period_ms": 10, "variables": ["gyro.x", "gyro.x"]}, "more than once: gyro.x"),
        ({"name": "t", "period_ms": 10, "variables": [{"name": "gyro.x", "as": "double"}]}, "as: double"),
        ({"period_ms": 10, "variables": ["gyro.x"]}, "'name'"),
    ],
)
def test_bad_configurations_say_what_is_wrong(data, message):
    with pytest.raises(UserFacingError, match=message):
        parse_config(data, "bad.yaml")


def test_presets_and_files_load(tmp_path):
    assert {"flight", "rates", "battery"} <= set(preset_names())
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nperiod_ms: 100\nvariables: [pm.vbat]\n")
    assert load_config(path).period_ms == 100
    path.write_text("name: [unclosed\n")
    with pytest.raises(UserFacingError, match="mine.yaml is not valid YAML"):
        load_config(path)
    with pytest.raises(UserFacingError, match="presets: "):
        load_preset("nope")
    broken = tmp_path / "toc.json"
    broken.write_text('{"gyro": {"x": {"ctype": "quaternion"}}}')
    with pytest.raises(UserFacingError, match="gyro.x has unknown ctype"):
        toc_from_cache(broken)


def test_timestamps_unwrap_across_24_bits():
    assert unwrap(None, 100) == 100
    assert unwrap(WRAP_MS - 5, 5) == WRAP_MS + 5
    assert unwrap(3 * WRAP_MS + 10, 20) == 3 * WRAP_MS + 20
    counters = BlockCounters(period_ms=10)
    stamps = [
        counters.update(raw, received_s=i * 0.01) for i, raw in enumerate([WRAP_MS - 20, WRAP_MS - 10, 0, 10])
    ]
    assert stamps == [WRAP_MS - 20, WRAP_MS - 10, WRAP_MS, WRAP_MS + 10]
    assert counters.dropped == 0 and counters.late == 0


def test_counters_count_drops_late_packets_and_delay():
    counters = BlockCounters(period_ms=10)
    arrivals = [(1000, 0.000), (1010, 0.010), (1050, 0.050), (1040, 0.052), (1060, 0.075), (1060, 0.076)]
    results = [counters.update(raw, at) for raw, at in arrivals]
    assert results == [1000, 1010, 1050, None, 1060, None]
    assert counters.dropped == 3  # 1020, 1030, 1040 never arrived in order
    assert counters.late == 2  # the reordered 1040 and the repeated 1060
    assert counters.max_delay_ms == pytest.approx(15.0)  # 1060 arrived at 75 ms, 15 ms after the fastest
    assert counters.received == 6


def test_merger_holds_the_latest_values_of_every_block(small_toc):
    spec = parse_config(
        {
            "name": "m",
            "period_ms": 10,
            "variables": [
                "motor.m1",
                "motor.m2",
                "motor.m3",
                "motor.m4",
                "stateEstimate.x",
                "stateEstimate.y",
                "pm.vbat",
            ],
        },
        "m.yaml",
    )
    resolved = resolve(spec, small_toc)
    lead, other = (b.name for b in resolved.blocks)
    merger = SampleMerger(resolved.blocks)
    first = merger.feed(
        LogData(
            lead,
            100,
            {
                "motor.m1": 1,
                "motor.m2": 2,
                "motor.m3": 3,
                "motor.m4": 4,
                "stateEstimate.x": 0.5,
                "stateEstimate.y": 0.25,
            },
            0.0,
        )
    )
    assert first.time_ms == 100 and math.isnan(first.values["pm.vbat"]) and first.stamps_ms[other] is None
    assert merger.feed(LogData(other, 105, {"pm.vbat": 4.1}, 0.005)) is None
    second = merger.feed(
        LogData(
            lead,
            110,
            {
                "motor.m1": 9,
                "motor.m2": 2,
                "motor.m3": 3,
                "motor.m4": 4,
                "stateEstimate.x": 0.6,
                "stateEstimate.y": 0.25,
            },
            0.01,
        )
    )
    assert (
        second.values["pm.vbat"] == 4.1 and second.values["motor.m1"] == 9 and second.stamps_ms[other] == 105
    )


class _FakeLog:
    def __init__(self):
        self.configs = []

    def add_config(self, config):
        self.configs.append(config)


class _FakeCf:
    def __init__(self):
        self.log = _FakeLog()


def test_log_session_runs_cflib_configs_and_hands_samples_over(small_toc, monkeypatch):
    from cflib.crazyflie.log import LogConfig

    started, deleted = [], []
    monkeypatch.setattr(LogConfig, "start", lambda self: started.append(self.name))
    monkeypatch.setattr(LogConfig, "delete", lambda self: deleted.append(self.name))
    resolved = resolve(load_preset("battery"), small_toc)
    cf, bus = _FakeCf(), EventBus()
    session = LogSession(cf, resolved, bus)
    session.start()
    assert started == ["battery"] and [v.name for v in cf.log.configs[0].variables] == ["pm.vbat", "pm.state"]
    config = cf.log.configs[0]
    config.data_received_cb.call(2000, {"pm.vbat": 3.9, "pm.state": 0}, config)  # as cflib's thread would
    config.data_received_cb.call(3000, {"pm.vbat": 3.8, "pm.state": 0}, config)
    config.error_cb.call(config, "block stopped")
    bus.publish("something else")
    samples = session.pump()
    assert [s.values["pm.vbat"] for s in samples] == [3.9, 3.8]
    assert session.errors == ["log block battery: block stopped"] and session.other_events == [
        "something else"
    ]
    session.stop()
    assert deleted == ["battery"]


def test_log_toc_suggests_same_name_in_other_groups():
    toc = LogToc({"stateEstimate.x": "float", "kalman.stateX": "float", "ctrltarget.x": "float"})
    assert "ctrltarget.x" in toc.close_names("target.x")
