"""The simulated firmware's log variables and parameters, with the firmware's group names, names and C
types (checked against a real TOC cache in tests/sim_fw/test_toc.py). Order is the TOC order.

Getters read live simulator state; parameter setters write the objects the control loops read, so a value
set over cflib changes the flight on the next tick. Read-only parameters have no setter.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from crazyflie_sim.firmware.patch import register_variables
from crazyflie_sim.firmware.variables import VariableTable

if TYPE_CHECKING:
    from crazyflie_sim.firmware.crazyflie import SimCrazyflie

FIRMWARE_REVISION0 = 0x2026_0800  # stands for "2026.08" (no git hash in a simulator)
FIRMWARE_REVISION1 = 0
ESTIMATOR_KALMAN = 2
CONTROLLER_PID = 1
AXES = ("roll", "pitch", "yaw")


def _attr(obj: object, name: str):
    return lambda: getattr(obj, name)


def _set_attr(obj: object, name: str, cast=float):
    return lambda value: setattr(obj, name, cast(value))


def build_tables(cf: SimCrazyflie) -> VariableTable:
    table = VariableTable()
    _log_variables(table, cf)
    _parameters(table, cf)
    return table


def _log_variables(t: VariableTable, cf: SimCrazyflie) -> None:
    est = cf.estimator.state
    ctl = cf.controller
    t.add_log("acc", "x", "float", lambda: cf.acc[0])
    t.add_log("acc", "y", "float", lambda: cf.acc[1])
    t.add_log("acc", "z", "float", lambda: cf.acc[2])
    t.add_log("gyro", "x", "float", lambda: cf.gyro[0])
    t.add_log("gyro", "y", "float", lambda: cf.gyro[1])
    t.add_log("gyro", "z", "float", lambda: cf.gyro[2])
    t.add_log("stabilizer", "roll", "float", _attr(est, "roll"))
    t.add_log("stabilizer", "pitch", "float", _attr(est, "pitch"))
    t.add_log("stabilizer", "yaw", "float", _attr(est, "yaw"))
    t.add_log("stabilizer", "thrust", "float", lambda: float(ctl.control[0]))
    for name in (
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "ax",
        "ay",
        "az",
        "roll",
        "pitch",
        "yaw",
        "qx",
        "qy",
        "qz",
        "qw",
    ):
        t.add_log("stateEstimate", name, "float", _attr(est, name))
    for name in ("cmd_thrust", "cmd_roll", "cmd_pitch", "cmd_yaw"):
        t.add_log("controller", name, "float", _attr(ctl, name))
    t.add_log("controller", "r_roll", "float", lambda: cf.gyro[0] * 0.017453292519943295)
    t.add_log("controller", "r_pitch", "float", lambda: -cf.gyro[1] * 0.017453292519943295)
    t.add_log("controller", "r_yaw", "float", lambda: cf.gyro[2] * 0.017453292519943295)
    t.add_log("controller", "accelz", "float", lambda: cf.acc[2])
    t.add_log("controller", "actuatorThrust", "float", _attr(ctl, "actuator_thrust"))
    for name, attr in (
        ("roll", "att_roll"), ("pitch", "att_pitch"), ("yaw", "att_yaw"),
        ("rollRate", "rate_roll"), ("pitchRate", "rate_pitch"), ("yawRate", "rate_yaw"),
    ):  # fmt: skip
        t.add_log("controller", name, "float", _attr(ctl, attr))
    for axis, pid in zip(AXES, (ctl.roll, ctl.pitch, ctl.yaw), strict=True):
        for suffix, attr in (("P", "out_p"), ("I", "out_i"), ("D", "out_d"), ("FF", "out_ff")):
            t.add_log("pid_attitude", f"{axis}_out{suffix}", "float", _attr(pid, attr))
    for k, axis in enumerate(AXES):
        t.add_log("pid_rate", f"{axis}_outP", "float", lambda k=k: cf.rate_terms("p", k))
        t.add_log("pid_rate", f"{axis}_outI", "float", lambda k=k: cf.rate_terms("i", k))
        t.add_log("pid_rate", f"{axis}_outD", "float", lambda k=k: cf.rate_terms("d", k))
        t.add_log("pid_rate", f"{axis}_outFF", "float", lambda k=k: cf.rate_ff(k))
    for name, pid in (("X", ctl.pos_x), ("Y", ctl.pos_y), ("Z", ctl.pos_z)):
        t.add_log("posCtl", f"target{name}", "float", _attr(pid, "desired"))
    for name, pid in (("VX", ctl.vel_x), ("VY", ctl.vel_y), ("VZ", ctl.vel_z)):
        t.add_log("posCtl", f"target{name}", "float", _attr(pid, "desired"))
    t.add_log("posCtl", "bodyVX", "float", _attr(ctl, "body_vx"))
    t.add_log("posCtl", "bodyVY", "float", _attr(ctl, "body_vy"))
    for name in ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch"):
        t.add_log("ctrltarget", name, "float", lambda name=name: float(getattr(cf.active_setpoint, name)))
    t.add_log(
        "ctrltarget", "yaw", "float", lambda: float(cf.active_setpoint.yaw_rate)
    )  # as stabilizer.c logs it
    for i in range(4):
        t.add_log("motor", f"m{i + 1}", "uint32_t", lambda i=i: cf.motor_ratio(i))
    for i in range(4):
        t.add_log("motor", f"m{i + 1}req", "int32_t", lambda i=i: cf.motor_requests[i])
    t.add_log("pm", "vbat", "float", lambda: cf.body.vbat)
    t.add_log("pm", "vbatMV", "uint16_t", lambda: int(cf.body.vbat * 1000))
    t.add_log("pm", "state", "int8_t", lambda: cf.power_state())
    t.add_log("pm", "batteryLevel", "uint8_t", lambda: cf.battery_level())
    t.add_log("kalman", "varPX", "float", lambda: cf.estimator.var[0])
    t.add_log("kalman", "varPY", "float", lambda: cf.estimator.var[1])
    t.add_log("kalman", "varPZ", "float", lambda: cf.estimator.var[2])
    t.add_log("supervisor", "info", "uint16_t", lambda: cf.supervisor_info)
    t.add_log("sys", "canfly", "uint8_t", lambda: int(cf.supervisor.can_fly))
    t.add_log("sys", "isFlying", "uint8_t", lambda: int(cf.supervisor.is_flying))
    t.add_log("sys", "isTumbled", "uint8_t", lambda: int(cf.supervisor.is_tumbled))
    t.add_log("sys", "armed", "int8_t", lambda: int(cf.supervisor.armed))


def _parameters(t: VariableTable, cf: SimCrazyflie) -> None:
    ctl = cf.controller
    gains = cf.rate_gains
    for axis, pid in zip(AXES, (ctl.roll, ctl.pitch, ctl.yaw), strict=True):
        for name, attr in (("kp", "kp"), ("ki", "ki"), ("kd", "kd"), ("kff", "kff")):
            t.add_param(
                "pid_attitude", f"{axis}_{name}", "float", _attr(pid, attr), _set_attr(pid, attr), True
            )
    t.add_param(
        "pid_attitude",
        "yawMaxDelta",
        "float",
        _attr(ctl, "yaw_max_delta"),
        _set_attr(ctl, "yaw_max_delta"),
        True,
    )
    t.add_param(
        "pid_attitude",
        "attFiltEn",
        "int8_t",
        lambda: int(cf.att_filter_enabled),
        cf.set_att_filter_enabled,
        True,
    )
    t.add_param(
        "pid_attitude", "attFiltCut", "float", lambda: cf.att_filter_cutoff, cf.set_att_filter_cutoff, True
    )
    for axis in AXES:
        for name, field in (("kp", "kp"), ("ki", "ki"), ("kd", "kd"), ("kff", "kff")):
            t.add_param(
                "pid_rate",
                f"{axis}_{name}",
                "float",
                lambda axis=axis, field=field: gains.get(axis, field),
                lambda value, axis=axis, field=field: gains.set(axis, field, value),
                True,
            )
    t.add_param(
        "pid_rate",
        "rateFiltEn",
        "int8_t",
        lambda: int(cf.rate_filter_enabled),
        cf.set_rate_filter_enabled,
        True,
    )
    for k, name in enumerate(("omxFiltCut", "omyFiltCut", "omzFiltCut")):
        t.add_param(
            "pid_rate",
            name,
            "float",
            lambda k=k: cf.rate_filter_cutoffs[k],
            lambda value, k=k: cf.set_rate_filter_cutoff(k, value),
            True,
        )
    for axis, pid in (("x", ctl.pos_x), ("y", ctl.pos_y), ("z", ctl.pos_z)):
        for name, attr in (("Kp", "kp"), ("Ki", "ki"), ("Kd", "kd"), ("Kff", "kff")):
            t.add_param("posCtlPid", f"{axis}{name}", "float", _attr(pid, attr), _set_attr(pid, attr), True)
    t.add_param(
        "posCtlPid",
        "thrustBase",
        "uint16_t",
        _attr(ctl, "thrust_base"),
        _set_attr(ctl, "thrust_base", int),
        True,
    )
    t.add_param(
        "posCtlPid",
        "thrustMin",
        "uint16_t",
        _attr(ctl, "thrust_min"),
        _set_attr(ctl, "thrust_min", int),
        True,
    )
    for name, attr in (
        ("rLimit", "r_limit"), ("pLimit", "p_limit"),
        ("xVelMax", "x_vel_max"), ("yVelMax", "y_vel_max"), ("zVelMax", "z_vel_max"),
    ):  # fmt: skip
        t.add_param("posCtlPid", name, "float", _attr(ctl, attr), _set_attr(ctl, attr), True)
    for axis, pid in (("vx", ctl.vel_x), ("vy", ctl.vel_y), ("vz", ctl.vel_z)):
        for name, attr in (("Kp", "kp"), ("Ki", "ki"), ("Kd", "kd"), ("KFF", "kff")):
            t.add_param("velCtlPid", f"{axis}{name}", "float", _attr(pid, attr), _set_attr(pid, attr), True)
    t.add_param("kalman", "resetEstimation", "uint8_t", lambda: 0, cf.set_reset_estimation)
    t.add_param(
        "locSrv", "extPosStdDev", "float", _attr(cf.estimator, "ext_std"), _set_attr(cf.estimator, "ext_std")
    )
    t.add_param("stabilizer", "estimator", "uint8_t", lambda: cf.estimator_type, cf.set_estimator_type)
    t.add_param("stabilizer", "controller", "uint8_t", lambda: cf.controller_type, cf.set_controller_type)
    t.add_param(
        "stabilizer",
        "stop",
        "uint8_t",
        _attr(cf.supervisor, "param_stop"),
        _set_attr(cf.supervisor, "param_stop", int),
    )
    t.add_param(
        "commander", "enHighLevel", "uint8_t", _attr(cf, "en_high_level"), _set_attr(cf, "en_high_level", int)
    )
    t.add_param(
        "powerDist",
        "idleThrust",
        "uint32_t",
        _attr(cf, "idle_thrust"),
        _set_attr(cf, "idle_thrust", int),
        True,
    )
    t.add_param("pm", "lowVoltage", "float", _attr(cf, "low_voltage"), _set_attr(cf, "low_voltage"), True)
    t.add_param(
        "pm",
        "criticalLowVoltage",
        "float",
        _attr(cf, "critical_low_voltage"),
        _set_attr(cf, "critical_low_voltage"),
        True,
    )
    if cf.config.usd_dir is not None:
        t.add_param("deck", "bcUSD", "uint8_t", lambda: 1)
    if cf.patch is not None:  # the firmware patch's parameters and log variables (docs/cf-patch-variables.md)
        register_variables(t, cf.patch, lambda: cf.controller_in_force)
    t.add_param("usd", "canLog", "uint8_t", lambda: int(cf.usd is not None and cf.usd.config_ok))
    t.add_param(
        "usd", "logging", "uint8_t", lambda: int(cf.usd is not None and cf.usd.enabled), cf.set_usd_logging
    )
    t.add_param("system", "selftestPassed", "int8_t", lambda: 1)
    t.add_param("system", "forceArm", "int8_t", _attr(cf, "force_arm"), _set_attr(cf, "force_arm", int))
    t.add_param("cpu", "flash", "uint16_t", lambda: 1024)
    for k in range(3):
        t.add_param("cpu", f"id{k}", "uint32_t", lambda k=k: cf.cpu_id[k])
    t.add_param("firmware", "revision0", "uint32_t", lambda: FIRMWARE_REVISION0)
    t.add_param("firmware", "revision1", "uint16_t", lambda: FIRMWARE_REVISION1)
    t.add_param("firmware", "modified", "uint8_t", lambda: 0)
