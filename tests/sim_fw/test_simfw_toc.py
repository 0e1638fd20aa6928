"""Log variable and parameter names and C types against the real TOC caches of the flown firmware; the
parameters really drive the simulation."""

from __future__ import annotations

import json

import pytest

from crazyflie_sim.firmware.crazyflie import SimCrazyflie

REQUIRED_LOG = [
    "gyro.x", "gyro.y", "gyro.z", "acc.x", "acc.y", "acc.z",
    "stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw", "stabilizer.thrust",
    *(f"stateEstimate.{n}" for n in ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw")),
    "controller.rollRate", "controller.pitchRate", "controller.yawRate",
    "controller.cmd_thrust", "controller.cmd_roll", "controller.cmd_pitch", "controller.cmd_yaw",
    *(f"pid_rate.{a}_out{t}" for a in ("roll", "pitch", "yaw") for t in "PID"),
    *(f"pid_attitude.{a}_out{t}" for a in ("roll", "pitch", "yaw") for t in "PID"),
    "pm.vbat", "pm.state", "kalman.varPX", "kalman.varPY", "kalman.varPZ", "supervisor.info",
    "motor.m1", "motor.m2", "motor.m3", "motor.m4",
]  # fmt: skip
REQUIRED_PARAMS = [
    *(f"pid_rate.{a}_{g}" for a in ("roll", "pitch", "yaw") for g in ("kp", "ki", "kd", "kff")),
    *(f"pid_attitude.{a}_{g}" for a in ("roll", "pitch", "yaw") for g in ("kp", "ki", "kd", "kff")),
    *(f"posCtlPid.{a}{g}" for a in "xyz" for g in ("Kp", "Ki", "Kd", "Kff")),
    *(f"velCtlPid.{a}{g}" for a in ("vx", "vy", "vz") for g in ("Kp", "Ki", "Kd", "KFF")),
    "kalman.resetEstimation", "stabilizer.controller", "stabilizer.estimator", "commander.enHighLevel",
    "usd.logging", "firmware.revision0", "firmware.revision1", "system.selftestPassed",
]  # fmt: skip


def test_required_names_exist():
    table = SimCrazyflie().variables
    logs = {v.full_name for v in table.log_variables()}
    params = {v.full_name for v in table.params()}
    assert not [n for n in REQUIRED_LOG if n not in logs]
    assert not [n for n in REQUIRED_PARAMS if n not in params]


@pytest.mark.parametrize(("kind", "cache_name"), [("log", "91B1FCA8.json"), ("param", "5FDBF7E7.json")])
def test_names_and_types_match_the_real_toc_cache(shared_data, kind, cache_name):
    cache = json.loads((shared_data / "crazyflie-suite" / "toc_cache" / cache_name).read_text())
    table = SimCrazyflie().variables
    variables = table.log_variables() if kind == "log" else table.params()
    checked, wrong = 0, []
    for var in variables:
        entry = cache.get(var.group, {}).get(var.name)
        if entry is None:
            continue  # newer than the flown firmware (e.g. supervisor.info) or sim-specific
        checked += 1
        if entry["ctype"] != var.ctype:
            wrong.append(f"{var.full_name}: {var.ctype} here, {entry['ctype']} in the cache")
        if kind == "param" and bool(entry["access"]) != (var.set is None):
            wrong.append(f"{var.full_name}: read-only={var.set is None} here, access={entry['access']} there")
    assert not wrong
    assert checked > (60 if kind == "log" else 60)


def test_setting_a_rate_gain_changes_the_rate_pid():
    cf = SimCrazyflie()
    kp = cf.variables.find_param("pid_rate.roll_kp")
    assert kp.get() == pytest.approx(250.0)
    kp.set(100.0)
    assert cf.rate_gains.gains["roll"].kp == 100.0
    cf.variables.find_param("pid_rate.rateFiltEn").set(1)
    assert cf.rate_gains.gains["pitch"].d_lpf_cutoff_hz == 30.0


def test_setting_outer_loop_gains_reaches_the_controller():
    cf = SimCrazyflie()
    cf.variables.find_param("posCtlPid.xKp").set(1.5)
    cf.variables.find_param("velCtlPid.vzKi").set(10.0)
    cf.variables.find_param("pid_attitude.yaw_kd").set(0.0)
    cf.variables.find_param("posCtlPid.thrustBase").set(38000)
    ctl = cf.controller
    assert (ctl.pos_x.kp, ctl.vel_z.ki, ctl.yaw.kd, ctl.thrust_base) == (1.5, 10.0, 0.0, 38000)


def test_a_stiffer_rate_gain_changes_the_flight():
    def roll_trace(kp: float) -> list[float]:
        cf = SimCrazyflie(seed=1)
        cf.variables.find_param("pid_rate.roll_kp").set(kp)
        cf.advance(0.5)
        cf.hl_takeoff(0.5, 1.0)
        cf.advance(1.5)
        return [
            cf.variables.find_log("pid_rate.roll_outP").get() for _ in range(20) if cf.advance(0.01) is None
        ]

    assert roll_trace(250.0) != roll_trace(120.0)


def test_packed_values_have_the_declared_sizes():
    cf = SimCrazyflie()
    cf.advance(0.2)
    for var in cf.variables.log_variables() + cf.variables.params():
        assert len(var.pack()) == var.size, var.full_name
