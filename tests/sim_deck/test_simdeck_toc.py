"""The simulated firmware's TOC carries every variable of the patch (cf_firmware_patch/variables.yaml) with
its name, C type, access and boot value, and the parameters reach the patch's state machine."""

from __future__ import annotations

import pytest
import yaml

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.patch_c.link_state import AXIS_PITCH, AXIS_YAW


@pytest.fixture(scope="module")
def patch_variables(repo_root):
    return yaml.safe_load((repo_root / "cf_firmware_patch" / "variables.yaml").read_text())["variables"]


def test_every_patch_variable_is_in_the_simulated_toc_with_its_type(patch_variables):
    table = SimCrazyflie(SimConfig(teensy_deck=True)).variables
    logs = {v.full_name: v for v in table.log_variables()}
    params = {v.full_name: v for v in table.params()}
    wrong = []
    for entry in patch_variables:
        name = f"{entry['group']}.{entry['name']}"
        found = logs.get(name) if entry["kind"] == "log" else params.get(name)
        if found is None:
            wrong.append(f"{name}: missing ({entry['kind']})")
            continue
        if found.ctype != entry["type"]:
            wrong.append(f"{name}: {found.ctype} here, {entry['type']} in variables.yaml")
        if entry["kind"] != "log":
            if (found.set is None) != (entry["kind"] == "param_ro"):
                wrong.append(f"{name}: read-only={found.set is None}, kind {entry['kind']}")
            if name != "deck.bcTeensy" and found.get() != entry["default"]:
                wrong.append(f"{name}: boots at {found.get()}, variables.yaml says {entry['default']}")
    assert not wrong
    assert len(patch_variables) >= 40


def test_the_patch_is_only_flashed_with_the_deck_and_reports_no_deck_at_boot():
    plain = SimCrazyflie().variables
    assert not [v for v in plain.params() if v.group in ("snn_ctl", "deck")]
    cf = SimCrazyflie(SimConfig(teensy_deck=True))
    assert cf.variables.find_param("deck.bcTeensy").get() == 1
    assert cf.variables.find_log("snn_link.status").get() == 0  # "no deck", not OK
    cf.advance(0.1)
    assert cf.variables.find_log("snn_link.status").get() == 0
    assert cf.variables.find_log("snn_link.active").get() == 0


def test_parameters_reach_the_link_at_the_next_period():
    cf = SimCrazyflie(SimConfig(teensy_deck=True))
    v = cf.variables
    v.find_param("snn_ctl.enable").set(1)
    v.find_param("snn_ctl.enRoll").set(0)
    v.find_param("snn_ctl.enYaw").set(1)
    v.find_param("snn_ctl.gain").set(0.5)
    v.find_param("snn_ctl.recoverN").set(7)
    v.find_param("snn_ctl.trackErrMax").set(250.0)
    assert cf.patch.link.config.enable is False  # the firmware rereads its parameters each period
    cf.advance(0.004)
    config = cf.patch.link.config
    assert config.enable and config.axis_mask == AXIS_PITCH | AXIS_YAW
    assert (config.gain, config.recover_after, config.track_err_max) == (0.5, 7, 250.0)
    assert v.find_param("snn_ctl.recoverN").get() == 7


def test_without_a_deck_the_patched_firmware_flies_the_stock_pid_bit_for_bit():
    runs = []
    for config in (SimConfig(teensy_deck=True), SimConfig(teensy_deck=True)):
        cf = SimCrazyflie(config, seed=2)
        if not runs:
            cf.set_rate_stage(cf.stock_rate_stage)  # the unpatched rate loop
        cf.advance(0.5)
        cf.hl_takeoff(1.0, 2.0)
        cf.advance(2.5)
        runs.append((cf.true_state(), cf.controller.last_rate.pid_output))
        if cf.controller.rate_stage is cf.patch:
            assert cf.variables.find_log("snn_link.status").get() == 0
            assert (
                cf.variables.find_log("pid_rate.roll_output").get() == cf.controller.last_rate.pid_output[0]
            )
    assert runs[0] == runs[1]
    assert runs[0][0].position[2] > 0.8
