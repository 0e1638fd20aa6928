"""A small stand-in for sim-fw's SimCrazyflie with the same method names, recording every call."""

from __future__ import annotations

import math
import time

from crazyflie_sim.firmware.variables import VariableTable


class StandInCrazyflie:
    """Records every call; a few log variables and params, one persistent; time runs on the wall clock."""

    def __init__(self, extra_log: int = 0) -> None:
        self.variables = VariableTable()
        self.calls: list[tuple] = []
        self.appchannel_sink = None
        self.armed = False
        self._t0 = time.monotonic()
        self._console = ["SYS: Crazyflie simulator stand-in\n"]
        self.values = {"kp": 250.0, "count": 7, "ro": 3, "mode": 1, "nvm": 1.5}
        var = self.variables
        var.add_log("stabilizer", "roll", "float", lambda: 1.25)
        var.add_log("stabilizer", "thrust", "uint16_t", lambda: 40000)
        var.add_log("gyro", "x", "float", lambda: math.sin(self.time_s))
        var.add_log("gyro", "y", "float", lambda: -2.5)
        var.add_log("gyro", "z", "int16_t", lambda: -12)
        var.add_log("sys", "tick", "uint32_t", lambda: int(self.time_s * 1000))
        var.add_log("supervisor", "info", "uint16_t", lambda: 0b1011 if self.armed else 0b1001)
        for i in range(extra_log):
            var.add_log("extra", f"v{i}", "float", lambda i=i: float(i))
        var.add_param("pid_rate", "roll_kp", "float", lambda: self.values["kp"], self._setter("kp"))
        var.add_param("test", "count", "uint8_t", lambda: self.values["count"], self._setter("count"))
        var.add_param("test", "ro", "int32_t", lambda: self.values["ro"])
        var.add_param(
            "stabilizer", "controller", "uint8_t", lambda: self.values["mode"], self._setter("mode")
        )
        var.add_param(
            "test", "nvm", "float", lambda: self.values["nvm"], self._setter("nvm"), persistent=True
        )

    def _setter(self, key):
        def set_value(value):
            self.values[key] = value
            self.calls.append(("set", key, value))

        return set_value

    @property
    def time_s(self) -> float:
        return time.monotonic() - self._t0

    def console_lines(self):
        lines, self._console = self._console, []
        return lines

    def request_arming(self, armed):
        self.armed = bool(armed)
        self.calls.append(("request_arming", armed))
        return True

    def appchannel_receive(self, data):
        self.calls.append(("appchannel_receive", bytes(data)))
        if self.appchannel_sink is not None:
            self.appchannel_sink(bytes(reversed(data)))

    def __getattr__(self, name):
        # Every other SimCrazyflie method: record the call.
        if name.startswith(("setpoint_", "notify_", "hl_", "ext", "emergency_")):

            def record(*args):
                self.calls.append((name, *args))

            return record
        raise AttributeError(name)

    def calls_named(self, name):
        return [call for call in self.calls if call[0] == name]


def wait_for(predicate, timeout_s: float = 3.0, period_s: float = 0.01) -> bool:
    """Poll predicate until true or timeout; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())
