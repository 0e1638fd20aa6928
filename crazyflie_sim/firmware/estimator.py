"""The state estimate the controller flies on, standing in for the Kalman estimator (``stateEstimate.*``).

Attitude, rates and acceleration: the true values plus white noise (the real Kalman filter's attitude is
good to a fraction of a degree). Velocity, every 10 ms: the true velocity plus white noise through a
first-order lag ``v <- v + (1 - exp(-dt / velocity_lag_s)) (v_true + noise - v)``: the real filter infers
velocity from delayed, noisy positions and lags behind. Position, every 10 ms:

- without external position: the true position and velocity plus white noise, as if a perfect
  positioning system fed the filter;
- with ``extpos``/``extpose`` received within the last ``EXTPOS_TIMEOUT_S``: a per-axis Kalman filter
  on position (its variances start at the initial ones when the first measurement after a gap arrives:
  the virtual positioning system is gone), predicted with the estimated velocity and corrected by each
  measurement::

      predict:  x <- x + v dt,      P <- P + q dt           (q = POSITION_PROCESS_NOISE)
      update:   K = P / (P + R),    x <- x + K (z - x),     P <- (1 - K) P,     R = extPosStdDev^2

  ``extpose`` fuses its position the same way; its orientation is not needed (the attitude estimate is
  already the true one plus noise).

``kalman.varPX/varPY/varPZ`` are these P (with the virtual positioning system they follow the same
recursion with its noise), so after ``kalman.resetEstimation`` (P back to the firmware's initial
variances, 100^2 m^2 in x/y and 1 m^2 in z) they fall below 0.001 within a few updates, which is what
cflib's ``reset_estimator`` waits for.
"""

from __future__ import annotations

import math

import numpy as np

from crazyflie_sim.firmware.setpoint import StateEstimate
from crazyflie_sim.physics import GRAVITY, BodyState, euler_deg

EXTPOS_TIMEOUT_S = 1.0
POSITION_PROCESS_NOISE = 1e-4  # m^2/s
INITIAL_VAR_XY = 100.0**2
INITIAL_VAR_Z = 1.0
ESTIMATE_BLOCK = 1024


class Estimator:
    def __init__(
        self,
        rng: np.random.Generator,
        position_noise_m: float = 0.0005,
        velocity_noise_mps: float = 0.005,
        attitude_noise_deg: float = 0.05,
        velocity_lag_s: float = 0.0,
    ) -> None:
        self.rng = rng
        self.position_noise = position_noise_m
        self.velocity_noise = velocity_noise_mps
        self.attitude_noise = attitude_noise_deg
        self.velocity_lag = velocity_lag_s
        self.ext_std = 0.01  # locSrv.extPosStdDev
        self.state = StateEstimate()
        self.var = [INITIAL_VAR_XY, INITIAL_VAR_XY, INITIAL_VAR_Z]
        self.last_extpos_s = -1e9
        self._block: list[list[float]] = []
        self._index = ESTIMATE_BLOCK

    def _noise(self) -> list[float]:
        if self._index >= ESTIMATE_BLOCK:
            self._block = self.rng.standard_normal((ESTIMATE_BLOCK, 9)).tolist()
            self._index = 0
        row = self._block[self._index]
        self._index += 1
        return row

    def reset(self, body: BodyState) -> None:
        """``kalman.resetEstimation``: variances back to the initial ones, position from the truth."""
        self.var = [INITIAL_VAR_XY, INITIAL_VAR_XY, INITIAL_VAR_Z]
        s = self.state
        s.x, s.y, s.z = body.px, body.py, body.pz
        s.vx = s.vy = s.vz = 0.0

    def using_extpos(self, t: float) -> bool:
        return t - self.last_extpos_s < EXTPOS_TIMEOUT_S

    def update_attitude(self, body: BodyState) -> None:
        """Every 2 ms: attitude (legacy pitch sign) and quaternion."""
        n = self._noise()
        roll, pitch, yaw = euler_deg(body)
        s = self.state
        a = self.attitude_noise
        s.roll = roll + a * n[0]
        s.pitch = -(pitch + a * n[1])
        s.yaw = yaw + a * n[2]
        s.qw, s.qx, s.qy, s.qz = body.qw, body.qx, body.qy, body.qz

    def update_position(self, body: BodyState, t: float, dt: float) -> None:
        """Every 10 ms: velocity, acceleration and (without extpos) position."""
        n = self._noise()
        s = self.state
        vn = self.velocity_noise
        blend = 1.0 if self.velocity_lag <= 0.0 else 1.0 - math.exp(-dt / self.velocity_lag)
        s.vx += blend * (body.vx + vn * n[3] - s.vx)
        s.vy += blend * (body.vy + vn * n[4] - s.vy)
        s.vz += blend * (body.vz + vn * n[5] - s.vz)
        fx, fy, fz = body.spec_force
        s.ax, s.ay, s.az = fx / GRAVITY, fy / GRAVITY, fz / GRAVITY - 1.0
        if self.using_extpos(t):
            s.x += s.vx * dt
            s.y += s.vy * dt
            s.z += s.vz * dt
            q = POSITION_PROCESS_NOISE * dt
            self.var = [v + q for v in self.var]
            return
        pn = self.position_noise
        meas = (body.px + pn * n[6], body.py + pn * n[7], body.pz + pn * n[8])
        r = max(pn * pn, 1e-8)
        est = [s.x, s.y, s.z]
        for k in range(3):
            p = self.var[k] + POSITION_PROCESS_NOISE * dt
            gain = p / (p + r)
            est[k] += gain * (meas[k] - est[k])
            self.var[k] = (1.0 - gain) * p
        s.x, s.y, s.z = est

    def extpos(self, x: float, y: float, z: float, t: float) -> None:
        if not self.using_extpos(t):  # the virtual positioning system stops: no position sensor so far
            self.var = [INITIAL_VAR_XY, INITIAL_VAR_XY, INITIAL_VAR_Z]
        s = self.state
        r = max(self.ext_std * self.ext_std, 1e-8)
        est = [s.x, s.y, s.z]
        for k, meas in enumerate((x, y, z)):
            p = self.var[k]
            gain = p / (p + r)
            est[k] += gain * (meas - est[k])
            self.var[k] = (1.0 - gain) * p
        s.x, s.y, s.z = est
        self.last_extpos_s = t

    def extpose(
        self, x: float, y: float, z: float, qx: float, qy: float, qz: float, qw: float, t: float
    ) -> None:
        self.extpos(x, y, z, t)
