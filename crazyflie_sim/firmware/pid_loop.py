"""``pidUpdate`` of firmware 2026.08 (``src/utils/src/pid.c``) for the attitude and position loops.

The rate loop uses ``training.pid`` (the 2023.02 rate PID the paper flew, D on the error). The outer loops
of firmware 2026.08 differ from it in ways that matter here, so they get this small float64 version::

    e     = desired - measured            (wrapped to +-180 for the yaw angle)
    P     = kp e
    delta = -(measured - prev_measured)   (wrapped for yaw)  -> D on the measurement: no derivative kick
    deriv = lpf2p(delta / dt) if the D filter is enabled else delta / dt
    D     = kd deriv
    integ = clamp(integ + e dt, +-iLimit)   (iLimit 0: unclamped; default 5000)
    I     = ki integ;  FF = kff desired
    out   = clamp(P + D + I + FF, +-outputLimit)   (outputLimit 0: unclamped)
    pidReset(actual): e = 0, prev_measured = actual, integ = 0, deriv = 0
"""

from __future__ import annotations

from crazyflie_sim.firmware.filters import Lpf2p

DEFAULT_PID_INTEGRATION_LIMIT = 5000.0


class FirmwarePid:
    """One PidObject: gains (mutable: parameters write them) and state."""

    __slots__ = (
        "kp", "ki", "kd", "kff", "i_limit", "output_limit", "dt", "is_yaw", "d_filter",
        "desired", "error", "prev_measured", "integ", "deriv", "out_p", "out_i", "out_d", "out_ff",
    )  # fmt: skip

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        kff: float,
        dt: float,
        i_limit: float = DEFAULT_PID_INTEGRATION_LIMIT,
        is_yaw: bool = False,
        d_filter_hz: float | None = None,
    ) -> None:
        self.kp, self.ki, self.kd, self.kff = kp, ki, kd, kff
        self.i_limit = i_limit
        self.output_limit = 0.0
        self.dt = dt
        self.is_yaw = is_yaw
        self.d_filter = Lpf2p(1.0 / dt, d_filter_hz) if d_filter_hz else None
        self.desired = 0.0
        self.error = 0.0
        self.prev_measured = 0.0
        self.integ = 0.0
        self.deriv = 0.0
        self.out_p = self.out_i = self.out_d = self.out_ff = 0.0

    def update(self, desired: float, measured: float) -> float:
        self.desired = desired
        error = desired - measured
        delta = self.prev_measured - measured
        if self.is_yaw:
            if error > 180.0:
                error -= 360.0
            elif error < -180.0:
                error += 360.0
            if delta > 180.0:
                delta -= 360.0
            elif delta < -180.0:
                delta += 360.0
        self.error = error
        out_p = self.kp * error
        deriv = delta / self.dt
        if self.d_filter is not None:
            deriv = self.d_filter.apply(deriv)
        if deriv != deriv:  # NaN
            deriv = 0.0
        self.deriv = deriv
        out_d = self.kd * deriv
        integ = self.integ + error * self.dt
        limit = self.i_limit
        if limit != 0.0:
            integ = -limit if integ < -limit else (limit if integ > limit else integ)
        self.integ = integ
        out_i = self.ki * integ
        out_ff = self.kff * desired
        self.out_p, self.out_i, self.out_d, self.out_ff = out_p, out_i, out_d, out_ff
        output = out_p + out_d + out_i + out_ff
        out_limit = self.output_limit
        if out_limit != 0.0:
            output = -out_limit if output < -out_limit else (out_limit if output > out_limit else output)
        self.prev_measured = measured
        return output

    def reset(self, actual: float) -> None:
        self.error = 0.0
        self.prev_measured = actual
        self.integ = 0.0
        self.deriv = 0.0

    def set_filter(self, cutoff_hz: float | None) -> None:
        """``filterReset``: a fresh filter (or none) at the loop's rate."""
        self.d_filter = Lpf2p(1.0 / self.dt, cutoff_hz) if cutoff_hz else None
