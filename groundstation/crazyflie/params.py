"""Parameters over cflib, confirmed: ``set_param`` waits until the Crazyflie echoes the new value; and a
single log variable read once (``read_log_once``: a one-off log block, deleted after its first sample).

cflib's ``param.set_value`` only queues the write; the firmware answers each write with the value it
stored, which cflib reports through the parameter's update callback. Waiting for that echo (at most
``PARAM_TIMEOUT_S``) is what makes a switch such as ``snn_ctl.enable`` safe to rely on before a take-off.
"""

from __future__ import annotations

import threading

from cflib.crazyflie.log import LogConfig

from neurocf_common.errors import UserFacingError

PARAM_TIMEOUT_S = 2.0


def set_param(cf, name: str, value: float, timeout_s: float = PARAM_TIMEOUT_S) -> None:
    """Set a parameter and wait until the Crazyflie confirms it."""
    group, _, short = name.partition(".")
    confirmed = threading.Event()

    def updated(_name: str, _value: str) -> None:
        confirmed.set()

    cf.param.add_update_callback(group=group, name=short, cb=updated)
    try:
        cf.param.set_value(name, value)
        if not confirmed.wait(timeout_s):
            raise UserFacingError(f"the Crazyflie did not confirm {name} = {value} within {timeout_s:g} s")
    except KeyError as exc:
        raise UserFacingError(f"the firmware has no parameter {name}") from exc
    except AttributeError as exc:
        raise UserFacingError(f"parameter {name} is read-only") from exc
    finally:
        cf.param.remove_update_callback(group=group, name=short, cb=updated)


def has_param(cf, name: str) -> bool:
    group, _, short = name.partition(".")
    return short in (cf.param.toc.toc.get(group, {}) if cf.param.toc else {})


def get_param(cf, name: str) -> str:
    """A parameter's value as cflib holds it (a string), after the TOC download."""
    try:
        return cf.param.get_value(name)
    except KeyError as exc:
        raise UserFacingError(f"the firmware has no parameter {name}") from exc


def has_log(cf, name: str) -> bool:
    group, _, short = name.partition(".")
    return short in (cf.log.toc.toc.get(group, {}) if cf.log.toc else {})


def read_log_once(cf, name: str, timeout_s: float = PARAM_TIMEOUT_S) -> float:
    """One sample of the log variable ``name`` (a log block at 10 ms, deleted after it answers)."""
    group, _, short = name.partition(".")
    ctype = cf.log.toc.toc[group][short].ctype
    config = LogConfig(name=f"read-{name}", period_in_ms=10)
    config.add_variable(name, ctype)
    received = threading.Event()
    value: list[float] = []

    def on_data(_timestamp, data, _config) -> None:
        if not value:
            value.append(float(data[name]))
            received.set()

    config.data_received_cb.add_callback(on_data)
    cf.log.add_config(config)
    config.start()
    try:
        if not received.wait(timeout_s):
            raise UserFacingError(f"the Crazyflie sent no value of {name} within {timeout_s:g} s")
    finally:
        config.delete()
    return value[0]
