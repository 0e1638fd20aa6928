"""``controller_pid.c`` with ``position_controller_pid.c`` and ``attitude_pid_controller.c`` (2026.08).

Run from the 1 kHz stabilizer loop with its tick counter::

    every 2 ms (ATTITUDE_RATE 500 Hz):  yaw setpoint (absolute, or integrated from a yaw rate)
    every 10 ms (POSITION_RATE 100 Hz): position PID -> velocity PID -> roll, pitch, thrust
                                        pitch = -PID_vx(body vx),  roll = -PID_vy(body vy), both +-20 deg
                                        thrust = 1000 PID_vz(vz) + thrustBase, >= thrustMin, <= 65535
    every 2 ms: manual thrust/attitude when x/y/z are disabled; attitude PID -> rate setpoints (replaced
                by the setpoint's rates in velocity mode); the rate stage (gyro.x, -gyro.y, gyro.z) ->
                int16 roll, pitch, yaw; control yaw = -yaw
    thrust == 0: all commands 0 and every PID reset (pidReset), yaw setpoint := current yaw
    setpoint modes changed: every PID reset (no control bump)

Gains and limits are the platform defaults of the cf2 (``platform_defaults_cf2.h``); the ``pid_attitude``,
``posCtlPid`` and ``velCtlPid`` parameters write the ``FirmwarePid`` objects here directly.
"""

from __future__ import annotations

import math

from crazyflie_sim.firmware.pid_loop import FirmwarePid
from crazyflie_sim.firmware.rate_stage import RateInput, RateOutput, RateStage
from crazyflie_sim.firmware.setpoint import MODE_ABS, MODE_DISABLE, MODE_VELOCITY, Setpoint, StateEstimate

ATTITUDE_DT = 1.0 / 500.0
POSITION_DT = 1.0 / 100.0
TICKS_PER_ATTITUDE = 2  # RATE_MAIN_LOOP 1000 / ATTITUDE_RATE 500
TICKS_PER_POSITION = 10
UINT16_MAX = 65535
THRUST_SCALE = 1000.0
RP_LIMIT_OVERHEAD = 1.10
VEL_MAX_OVERHEAD = 1.10
POS_FILTER_HZ = 20.0  # PID_POS_*_FILT_CUTOFF, PID_VEL_*_FILT_CUTOFF (enabled by default)


def cap_angle(angle: float) -> float:
    while angle > 180.0:
        angle -= 360.0
    while angle < -180.0:
        angle += 360.0
    return angle


class PidController:
    def __init__(self, rate_stage: RateStage) -> None:
        self.rate_stage = rate_stage
        self.roll = FirmwarePid(6.0, 3.0, 0.0, 0.0, ATTITUDE_DT, i_limit=20.0)
        self.pitch = FirmwarePid(6.0, 3.0, 0.0, 0.0, ATTITUDE_DT, i_limit=20.0)
        self.yaw = FirmwarePid(6.0, 1.0, 0.35, 0.0, ATTITUDE_DT, i_limit=360.0, is_yaw=True)
        self.yaw_max_delta = 0.0
        self.pos_x = FirmwarePid(2.0, 0.0, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.pos_y = FirmwarePid(2.0, 0.0, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.pos_z = FirmwarePid(2.0, 0.5, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.vel_x = FirmwarePid(25.0, 1.0, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.vel_y = FirmwarePid(25.0, 1.0, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.vel_z = FirmwarePid(25.0, 15.0, 0.0, 0.0, POSITION_DT, d_filter_hz=POS_FILTER_HZ)
        self.thrust_base = 36000
        self.thrust_min = 20000
        self.r_limit = 20.0
        self.p_limit = 20.0
        self.x_vel_max = 1.0
        self.y_vel_max = 1.0
        self.z_vel_max = 1.0
        # outputs and what the log group "controller" shows
        self.att_roll = self.att_pitch = self.att_yaw = 0.0  # attitudeDesired
        self.rate_roll = self.rate_pitch = self.rate_yaw = 0.0  # rateDesired
        self.actuator_thrust = 0.0
        self.cmd_thrust = self.cmd_roll = self.cmd_pitch = self.cmd_yaw = 0.0
        self.control = (0.0, 0, 0, 0)  # thrust, roll, pitch, yaw as the power distribution takes them
        self.last_rate: RateOutput | None = None
        self._previous_modes: tuple[int, ...] | None = None
        self._previous_setpoint: Setpoint | None = None
        self.body_vx = self.body_vy = 0.0

    def reinitialize(self, state: StateEstimate) -> None:
        """``controllerPidReinitialize``: reset every PID (and the position filters) at the current state."""
        for pid, actual in ((self.pos_x, state.x), (self.pos_y, state.y), (self.pos_z, state.z)):
            pid.reset(actual)
        for pid in (self.vel_x, self.vel_y, self.vel_z):
            pid.reset(0.0)
        for pid in (self.pos_x, self.pos_y, self.pos_z, self.vel_x, self.vel_y, self.vel_z):
            if pid.d_filter is not None:  # filterReset: same cutoff, empty delay line
                pid.d_filter.reset()
        self.roll.reset(state.roll)
        self.pitch.reset(state.pitch)
        self.yaw.reset(state.yaw)
        self.rate_stage.reset()
        self.att_roll = state.roll
        self.att_pitch = state.pitch

    def update(
        self, sp: Setpoint, state: StateEstimate, gyro: tuple[float, float, float], tick: int, time_s: float
    ) -> tuple[float, int, int, int]:
        if sp is not self._previous_setpoint:  # a new setpoint object: compare its modes
            self._previous_setpoint = sp
            modes = sp.modes()
            if modes != self._previous_modes:
                self._previous_modes = modes
                self.reinitialize(state)
        attitude_tick = tick % TICKS_PER_ATTITUDE == 0
        if attitude_tick:
            if sp.mode_yaw == MODE_VELOCITY:
                self.att_yaw = cap_angle(self.att_yaw + sp.yaw_rate * ATTITUDE_DT)
                if self.yaw_max_delta != 0.0:
                    delta = cap_angle(self.att_yaw - state.yaw)
                    if delta > self.yaw_max_delta:
                        self.att_yaw = state.yaw + self.yaw_max_delta
                    elif delta < -self.yaw_max_delta:
                        self.att_yaw = state.yaw - self.yaw_max_delta
            elif sp.mode_yaw == MODE_ABS:
                self.att_yaw = sp.yaw
            self.att_yaw = cap_angle(self.att_yaw)
        if tick % TICKS_PER_POSITION == 0:
            self._position(sp, state)
        thrust, roll, pitch, yaw = self.control
        if attitude_tick:
            if sp.mode_z == MODE_DISABLE:
                self.actuator_thrust = sp.thrust
            if sp.mode_x == MODE_DISABLE or sp.mode_y == MODE_DISABLE:
                self.att_roll = sp.roll
                self.att_pitch = sp.pitch
            self.rate_roll = self.roll.update(self.att_roll, state.roll)
            self.rate_pitch = self.pitch.update(self.att_pitch, state.pitch)
            self.rate_yaw = self.yaw.update(self.att_yaw, state.yaw)
            if sp.mode_roll == MODE_VELOCITY:
                self.rate_roll = sp.roll_rate
            if sp.mode_pitch == MODE_VELOCITY:
                self.rate_pitch = sp.pitch_rate
            out = self.rate_stage.step(
                RateInput(
                    (self.rate_roll, self.rate_pitch, self.rate_yaw),
                    (gyro[0], -gyro[1], gyro[2]),
                    self.actuator_thrust != 0,
                    time_s,
                )
            )
            self.last_rate = out
            roll, pitch, yaw = out.torque[0], out.torque[1], -out.torque[2]
            self.cmd_roll, self.cmd_pitch, self.cmd_yaw = float(roll), float(pitch), float(yaw)
            self.cmd_thrust = thrust
        thrust = self.actuator_thrust
        if thrust == 0:
            roll = pitch = yaw = 0
            self.cmd_thrust = self.cmd_roll = self.cmd_pitch = self.cmd_yaw = 0.0
            self.reinitialize(state)
            self.att_yaw = state.yaw
        self.control = (thrust, roll, pitch, yaw)
        return self.control

    def _position(self, sp: Setpoint, state: StateEstimate) -> None:
        """``positionController`` + ``velocityController``."""
        self.pos_x.output_limit = self.x_vel_max * VEL_MAX_OVERHEAD
        self.pos_y.output_limit = self.y_vel_max * VEL_MAX_OVERHEAD
        self.pos_z.output_limit = max(self.z_vel_max, 0.5) * VEL_MAX_OVERHEAD
        yaw = math.radians(state.yaw)
        cosyaw, sinyaw = math.cos(yaw), math.sin(yaw)
        vx, vy, vz = sp.vx, sp.vy, sp.vz
        if sp.mode_x == MODE_ABS:
            setp_body_x = sp.x * cosyaw + sp.y * sinyaw
            vx = self.pos_x.update(setp_body_x, state.x * cosyaw + state.y * sinyaw)
        elif not sp.velocity_body:
            vx = sp.vx * cosyaw + sp.vy * sinyaw
        if sp.mode_y == MODE_ABS:
            setp_body_y = -sp.x * sinyaw + sp.y * cosyaw
            vy = self.pos_y.update(setp_body_y, -state.x * sinyaw + state.y * cosyaw)
        elif not sp.velocity_body:
            vy = sp.vy * cosyaw - sp.vx * sinyaw
        if sp.mode_z == MODE_ABS:
            vz = self.pos_z.update(sp.z, state.z)

        self.vel_x.output_limit = self.p_limit * RP_LIMIT_OVERHEAD
        self.vel_y.output_limit = self.r_limit * RP_LIMIT_OVERHEAD
        self.vel_z.output_limit = UINT16_MAX / 2 / THRUST_SCALE
        self.body_vx = state.vx * cosyaw + state.vy * sinyaw
        self.body_vy = -state.vx * sinyaw + state.vy * cosyaw
        pitch = -self.vel_x.update(vx, self.body_vx)
        roll = -self.vel_y.update(vy, self.body_vy)
        self.att_roll = max(-self.r_limit, min(self.r_limit, roll))
        self.att_pitch = max(-self.p_limit, min(self.p_limit, pitch))
        thrust = self.vel_z.update(vz, state.vz) * THRUST_SCALE + self.thrust_base
        if thrust < self.thrust_min:
            thrust = self.thrust_min
        self.actuator_thrust = max(0.0, min(float(UINT16_MAX), thrust))
