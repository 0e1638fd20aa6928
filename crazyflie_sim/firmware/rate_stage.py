"""The seam between the attitude loop and the power distribution: the rate stage.

Every 2 ms the controller hands a ``RateInput`` (rate setpoints in deg/s, the gyro as the rate loop sees it:
``(gyro.x, -gyro.y, gyro.z)``, whether thrust is on, the simulator time) to a ``RateStage`` and gets back
a ``RateOutput``: the int16 torque commands per axis (roll, pitch, yaw before the controller's yaw sign
flip), which path flew each axis, and the stock PID's terms (logged as ``pid_rate.*``).

``StockPidRateStage`` is the firmware's rate PID (``training.pid.pid_step_axes``: ``pid_step``'s bits,
three axes at a time, with the gains of the ``pid_rate.*`` parameters). The firmware patch's hook
(``firmware/patch.py``, ``SnnPatch``) wraps one of these: it keeps the stock PID running every period
(bumpless switching and the logged terms), sends the inputs to the deck over the simulated UART, takes
whatever reply has arrived by ``time_s`` (never waits) and lets the patch's state machine choose, per
axis, the fresh reply's torque or the PID's. See docs/simulator.md.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple, Protocol

from training.pid import DEFAULT_RATE_GAINS, DT, PidGains, PidState, pid_step_axes, saturate_int16

SOURCE_PID = "pid"
SOURCE_SNN = "snn"


class RateInput(NamedTuple):
    setpoint_dps: tuple[float, float, float]
    gyro_dps: tuple[float, float, float]  # as the rate loop measures: (gyro.x, -gyro.y, gyro.z)
    thrust_on: bool
    time_s: float


class RateOutput(NamedTuple):
    torque: tuple[int, int, int]  # int16 commands for roll, pitch, yaw
    flown_by: tuple[str, str, str]  # SOURCE_PID or SOURCE_SNN per axis
    pid_p: tuple[float, float, float]
    pid_i: tuple[float, float, float]
    pid_d: tuple[float, float, float]
    pid_output: tuple[int, int, int]  # the stock PID's int16 commands (equal to torque when it flew)


class RateStage(Protocol):
    def step(self, inp: RateInput) -> RateOutput: ...

    def reset(self) -> None: ...


class RateGains:
    """The ``pid_rate.*`` gains as parameters see them (mutable; pid_step takes frozen PidGains)."""

    def __init__(self, gains: dict[str, PidGains] | None = None) -> None:
        self.gains = dict(gains or DEFAULT_RATE_GAINS)

    def get(self, axis: str, field: str) -> float:
        return getattr(self.gains[axis], field)

    def set(self, axis: str, field: str, value: float) -> None:
        self.gains[axis] = replace(self.gains[axis], **{field: float(value)})

    def set_filter(self, axis: str, cutoff_hz: float | None) -> None:
        """``rateFiltEn``/``om*FiltCut``: the D-term low-pass of the rate PID (None: off)."""
        self.gains[axis] = replace(self.gains[axis], d_lpf_cutoff_hz=cutoff_hz)


class StockPidRateStage:
    """The firmware's rate PID on three axes; reset after the update when thrust is 0 (controller_pid.c)."""

    def __init__(self, gains: RateGains | None = None, dt: float = DT) -> None:
        self.gains = gains or RateGains()
        self.dt = dt
        self.states = [PidState.zero(), PidState.zero(), PidState.zero()]

    def step(self, inp: RateInput) -> RateOutput:
        gains = self.gains.gains
        terms, self.states = pid_step_axes(
            (gains["roll"], gains["pitch"], gains["yaw"]),
            self.states,
            inp.setpoint_dps,
            inp.gyro_dps,
            self.dt,
        )
        if not inp.thrust_on:
            self.reset()
        output = (
            saturate_int16(terms[0].output),
            saturate_int16(terms[1].output),
            saturate_int16(terms[2].output),
        )
        return RateOutput(
            torque=output,
            flown_by=(SOURCE_PID, SOURCE_PID, SOURCE_PID),
            pid_p=(terms[0].p, terms[1].p, terms[2].p),
            pid_i=(terms[0].i, terms[1].i, terms[2].i),
            pid_d=(terms[0].d, terms[1].d, terms[2].d),
            pid_output=output,
        )

    def reset(self) -> None:
        self.states = [s.reset() for s in self.states]
