"""Rigid-body physics of a Crazyflie 2.1 quadrotor, its motors, battery and IMU, stepped at 1 kHz.

Frames: world x forward, y left, z up (gravity along -z); body x forward, y left, z up. The attitude is the
unit quaternion ``q = (w, x, y, z)`` rotating body vectors into the world. Motors in the firmware's order
(``power_distribution_quadrotor.c``): M1 front-right (+x, -y), M2 back-right, M3 back-left, M4 front-left;
M1 and M3 turn so that their reaction torque on the body is -z, M2 and M4 +z.

Per tick of ``dt`` (semi-implicit Euler: rates, then attitude with the new rates, then velocity, then
position with the new velocity)::

    motor command c_i (0..65535, after the firmware's battery compensation):
        f_cmd_i = c_i / 65535 * THRUST_MAX      if that is >= THRUST_MIN (else 0, as motors.c)
        f_cmd_i = min(f_cmd_i, f_avail(vbat))   f_avail: the firmware's cubic fit at full duty
    motor lag:  f_i += (f_cmd_i - f_i) * (1 - exp(-dt / tau_motor))
    thrust      T   = sum f_i                                (body +z)
    torques     tau_x = d (-f1 - f2 + f3 + f4),  d = arm / sqrt(2)
                tau_y = d (-f1 + f2 + f3 - f4)
                tau_z = k (-f1 + f2 - f3 + f4),  k = THRUST2TORQUE (m)
    rotation    J dw/dt = tau + tau_dist + tau_turbulence - w x (J w)
                dq/dt   = 1/2 q (x) (0, w)                   renormalised every tick
    translation m dv/dt = R(q) (0, 0, T) - m g e_z - c_drag v + F_gust + F_turbulence

Ground contact at z = 0: no tunnelling (z is clamped, downward velocity removed); while the thrust cannot
lift the airframe it rests: velocity and rates are zeroed and a small tilt is levelled by the legs, while a
tilt over ``TIP_OVER_DEG`` stays (tipped over: the accelerometer then shows it, as the tumble check needs).

IMU (sampled every tick, body frame): gyro in deg/s = w + bias + white noise + motor vibration
(a sinusoid whose frequency and amplitude follow the mean motor thrust, well above 50 Hz as in the real
logs); accelerometer in g = R^T (dv/dt + g e_z) / g + bias + white noise (on the ground the contact force
replaces dv/dt, so a resting airframe reads 1 g up). White noise comes from a seeded numpy Generator in
blocks, so a seed gives the same trajectory every run; the hot path is plain floats (numpy is slower than
Python arithmetic on 3-vectors).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

GRAVITY = 9.81
UINT16_MAX = 65535
TIP_OVER_DEG = 30.0
NOISE_BLOCK = 2048  # ticks of white noise drawn at once (6 channels)


@dataclass(frozen=True)
class Propellers:
    """Thrust curve of one propeller setup, from ``platform_defaults_cf2.h`` (battery-compensated case)."""

    name: str
    vmotor2thrust: tuple[float, float, float, float]  # thrust(v_motor) cubic coefficients, N
    thrust_min: float  # N per motor; below this the firmware switches the motor off
    thrust_max: float  # N per motor at command 65535
    thrust2torque: float  # m: yaw torque per newton of thrust


PROPELLERS = {
    "plus": Propellers(
        "plus",
        (-0.02476537915958403, 0.06523793527519485, -0.026792504967750107, 0.006776789303971145),
        0.012817578393224994,
        0.12,
        0.0069928948992470565,
    ),
    "legacy": Propellers(
        "legacy",
        (-0.014830744918356092, 0.04724465241828281, -0.01847364358025878, 0.005960923942142),
        0.012817578393224994,
        0.12,
        0.007350862856566459,
    ),
    "upgrade": Propellers(
        "upgrade",
        (0.006728127583707208, 0.01011557616217668, 0.010263198062061085, 0.0028358638322392503),
        0.01922636758983749,
        0.18,
        0.0051648627905205285,
    ),
}


@dataclass(frozen=True)
class PhysicsParams:
    """Airframe, motors, battery and sensor noise. Defaults: Crazyflie 2.1 (Förster 2015 inertia)."""

    mass: float = 0.029  # kg, airframe without deck
    arm: float = 0.046  # m, centre to motor
    inertia: tuple[float, float, float] = (1.395e-5, 1.436e-5, 2.173e-5)  # kg m^2, diagonal
    propellers: Propellers = PROPELLERS["legacy"]
    motor_tau: float = 0.02  # s, first-order motor/propeller lag (assumed; brushed 7x16 mm motors)
    drag: float = 0.01  # N s/m, linear aerodynamic drag (assumed)
    battery_rest_v: float = 4.05  # V, open-circuit voltage at start
    battery_r_ohm: float = 0.15  # internal resistance
    current_per_newton: float = 5.5  # A per N of total thrust (assumed, ~2 A in hover)
    battery_drain_v_per_s: float = 0.0015  # open-circuit drop while the motors draw current
    gyro_noise_dps: float = 0.1  # white noise std per sample
    gyro_bias_dps: float = 0.3  # std of the constant per-axis bias drawn from the seed
    gyro_vibration_dps: float = 1.8  # amplitude at full thrust (with the defaults: real logs' D-term RMS)
    vibration_hz: tuple[float, float] = (120.0, 260.0)  # frequency at zero / full thrust
    acc_noise_g: float = 0.01
    acc_bias_g: float = 0.005


@dataclass
class Disturbance:
    """External effects on demand. ``torque_nm`` is a constant body torque offset (the integral term has
    to cancel it); a gust is a world force between ``gust_start_s`` and ``gust_end_s``; ``extra_mass_kg``
    changes the mass (payload)."""

    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_start_s: float = 0.0
    gust_end_s: float = 0.0
    extra_mass_kg: float = 0.0
    turbulence_n: tuple[float, float, float] = (0.0, 0.0, 0.0)  # current random air force (see below)
    turbulence_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)  # current random air torque (body)


@dataclass(frozen=True)
class Turbulence:
    """Air that is never still (drafts in a flight hall, the airframe's own wake): per world axis a force and
    per body axis a torque, each an Ornstein-Uhlenbeck process with standard deviation ``std`` and
    correlation time ``tau``, advanced every ``dt``::

        f <- f - f dt / tau + std sqrt(2 dt / tau) n,   n ~ N(0, 1)
    """

    std_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tau_s: float = 1.0
    std_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_tau_s: float = 0.05

    @staticmethod
    def _ou(value, std, tau: float, normals, dt: float) -> tuple[float, float, float]:
        a = dt / tau
        b = math.sqrt(2.0 * a)
        return tuple(f - f * a + sd * b * n for f, sd, n in zip(value, std, normals, strict=True))  # type: ignore[return-value]

    def advance(self, dist: Disturbance, normals, dt: float) -> None:
        """``normals``: six standard normal numbers (force x, y, z, torque x, y, z)."""
        dist.turbulence_n = self._ou(dist.turbulence_n, self.std_n, self.tau_s, normals[:3], dt)
        dist.turbulence_nm = self._ou(dist.turbulence_nm, self.std_nm, self.torque_tau_s, normals[3:], dt)


@dataclass
class BodyState:
    """The true state (mutated in place by ``step_body``: one object per simulator, no copies per tick)."""

    px: float = 0.0
    py: float = 0.0
    pz: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0
    wx: float = 0.0  # body rates, rad/s
    wy: float = 0.0
    wz: float = 0.0
    motor_thrust: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])  # N, after the lag
    on_ground: bool = True
    spec_force: tuple[float, float, float] = (0.0, 0.0, GRAVITY)  # world specific force, m/s^2
    vbat: float = 4.05
    battery_rest_v: float = 4.05


def available_thrust(prop: Propellers, vbat: float) -> float:
    """Thrust of one motor at full duty (motor voltage = vbat), the cubic fit of the firmware."""
    c0, c1, c2, c3 = prop.vmotor2thrust
    return c0 + vbat * (c1 + vbat * (c2 + vbat * c3))


def motor_ratio(prop: Propellers, command: float, vbat: float) -> int:
    """The PWM ratio ``motorsCompensateBatteryVoltage`` derives from a thrust command (``motor.m1``)::

    f = command / 65535 * THRUST_MAX;  v_motor = inverse of the cubic fit at f;  ratio = 65535 v_motor / vbat
    """
    if vbat < 2.0:
        return 0
    thrust = command / UINT16_MAX * prop.thrust_max
    if thrust < prop.thrust_min:
        return 0
    c0, c1, c2, c3 = prop.vmotor2thrust
    # Cardano on c3 v^3 + c2 v^2 + c1 v + (c0 - f) = 0 (one real root in the fitted range)
    p = -c2 / (3 * c3)
    q = p**3 + (c2 * c1 - 3 * c3 * (c0 - thrust)) / (6 * c3 * c3)
    r = c1 / (3 * c3)
    qrp = math.sqrt(q * q + (r - p * p) ** 3)
    volts = (
        math.copysign(abs(q + qrp) ** (1 / 3), q + qrp) + math.copysign(abs(q - qrp) ** (1 / 3), q - qrp) + p
    )
    return min(int(UINT16_MAX * volts / vbat), UINT16_MAX)


class ImuNoise:
    """Seeded white noise in blocks, plus per-axis biases and the vibration phase."""

    def __init__(self, params: PhysicsParams, rng: np.random.Generator) -> None:
        self._rng = rng
        self._block: list[list[float]] = []
        self._index = NOISE_BLOCK
        self.gyro_bias = tuple(float(b) * params.gyro_bias_dps for b in rng.standard_normal(3))
        self.acc_bias = tuple(float(b) * params.acc_bias_g for b in rng.standard_normal(3))
        self.vibration_phase = float(rng.uniform(0.0, 2 * math.pi))

    def next(self) -> list[float]:
        if self._index >= NOISE_BLOCK:
            self._block = self._rng.standard_normal((NOISE_BLOCK, 6)).tolist()
            self._index = 0
        row = self._block[self._index]
        self._index += 1
        return row


@functools.cache
def _motor_lag(tau: float, dt: float) -> float:
    return 1.0 - math.exp(-dt / tau)


def step_body(
    p: PhysicsParams, s: BodyState, commands: list[float], dist: Disturbance, t: float, dt: float
) -> None:
    """Advance ``s`` by ``dt`` under the four motor commands (equations in the module docstring)."""
    prop = p.propellers
    f_avail = available_thrust(prop, s.vbat) if s.vbat >= 2.0 else 0.0
    lag = _motor_lag(p.motor_tau, dt)
    scale = prop.thrust_max / UINT16_MAX
    f_min = prop.thrust_min
    c1, c2, c3, c4 = commands
    f1, f2, f3, f4 = s.motor_thrust
    t1, t2, t3, t4 = c1 * scale, c2 * scale, c3 * scale, c4 * scale
    t1 = 0.0 if t1 < f_min else (f_avail if t1 > f_avail else t1)
    t2 = 0.0 if t2 < f_min else (f_avail if t2 > f_avail else t2)
    t3 = 0.0 if t3 < f_min else (f_avail if t3 > f_avail else t3)
    t4 = 0.0 if t4 < f_min else (f_avail if t4 > f_avail else t4)
    f1 += (t1 - f1) * lag
    f2 += (t2 - f2) * lag
    f3 += (t3 - f3) * lag
    f4 += (t4 - f4) * lag
    s.motor_thrust = [f1, f2, f3, f4]
    thrust = f1 + f2 + f3 + f4
    d = p.arm * 0.7071067811865476
    dtx, dty, dtz = dist.torque_nm
    ttx, tty, ttz = dist.turbulence_nm
    tx = d * (-f1 - f2 + f3 + f4) + dtx + ttx
    ty = d * (-f1 + f2 + f3 - f4) + dty + tty
    tz = prop.thrust2torque * (-f1 + f2 - f3 + f4) + dtz + ttz

    jx, jy, jz = p.inertia
    wx, wy, wz = s.wx, s.wy, s.wz
    wx, wy, wz = (
        wx + dt * (tx - wy * wz * (jz - jy)) / jx,
        wy + dt * (ty - wz * wx * (jx - jz)) / jy,
        wz + dt * (tz - wx * wy * (jy - jx)) / jz,
    )

    qw, qx, qy, qz = s.qw, s.qx, s.qy, s.qz
    h = 0.5 * dt
    nw = qw + h * (-qx * wx - qy * wy - qz * wz)
    nx = qx + h * (qw * wx + qy * wz - qz * wy)
    ny = qy + h * (qw * wy - qx * wz + qz * wx)
    nz = qz + h * (qw * wz + qx * wy - qy * wx)
    norm = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    qw, qx, qy, qz = nw * norm, nx * norm, ny * norm, nz * norm

    mass = p.mass + dist.extra_mass_kg
    # third column of R(q): the body z axis in the world
    bx = 2.0 * (qx * qz + qw * qy)
    by = 2.0 * (qy * qz - qw * qx)
    bz = 1.0 - 2.0 * (qx * qx + qy * qy)
    ax = (thrust * bx - p.drag * s.vx) / mass
    ay = (thrust * by - p.drag * s.vy) / mass
    az = (thrust * bz - p.drag * s.vz) / mass - GRAVITY
    tbx, tby, tbz = dist.turbulence_n
    ax += tbx / mass
    ay += tby / mass
    az += tbz / mass
    if dist.gust_start_s <= t < dist.gust_end_s:
        gx, gy, gz = dist.gust_force_n
        ax += gx / mass
        ay += gy / mass
        az += gz / mass
    vx = s.vx + ax * dt
    vy = s.vy + ay * dt
    vz = s.vz + az * dt
    px = s.px + vx * dt
    py = s.py + vy * dt
    pz = s.pz + vz * dt

    on_ground = False
    if pz <= 0.0:
        pz = 0.0
        if vz < 0.0:
            vz = 0.0
        if thrust * bz < mass * GRAVITY:  # resting: the floor carries the rest of the weight
            on_ground = True
            px, py = s.px, s.py  # friction: no sliding while it rests
            vx = vy = vz = 0.0
            wx = wy = wz = 0.0
            ax = ay = az = 0.0
            if bz > math.cos(math.radians(TIP_OVER_DEG)):  # on its legs: level, keep the heading
                yaw_norm = math.sqrt(qw * qw + qz * qz) or 1.0
                qw, qx, qy, qz = qw / yaw_norm, 0.0, 0.0, qz / yaw_norm

    s.px, s.py, s.pz, s.vx, s.vy, s.vz = px, py, pz, vx, vy, vz
    s.qw, s.qx, s.qy, s.qz = qw, qx, qy, qz
    s.wx, s.wy, s.wz = wx, wy, wz
    s.on_ground = on_ground
    s.spec_force = (ax, ay, az + GRAVITY)

    current = p.current_per_newton * thrust
    s.battery_rest_v -= p.battery_drain_v_per_s * dt * min(current / 2.0, 2.0)
    s.vbat = s.battery_rest_v - p.battery_r_ohm * current


def sample_imu(
    p: PhysicsParams, s: BodyState, noise: ImuNoise, dt: float
) -> tuple[float, float, float, float, float, float]:
    """One IMU sample: gyro (deg/s) and accelerometer (g) in the body frame (see the module docstring)."""
    n = noise.next()
    f1, f2, f3, f4 = s.motor_thrust
    thrust_fraction = (f1 + f2 + f3 + f4) / (4.0 * p.propellers.thrust_max)
    lo, hi = p.vibration_hz
    noise.vibration_phase = (
        noise.vibration_phase + 2 * math.pi * (lo + (hi - lo) * thrust_fraction) * dt
    ) % (2 * math.pi)
    amp = p.gyro_vibration_dps * thrust_fraction
    ph = noise.vibration_phase
    rad2deg = 57.29577951308232
    gb = noise.gyro_bias
    sigma = p.gyro_noise_dps
    gx = s.wx * rad2deg + gb[0] + sigma * n[0] + amp * math.sin(ph)
    gy = s.wy * rad2deg + gb[1] + sigma * n[1] + 0.8 * amp * math.sin(ph + 1.3)
    gz = s.wz * rad2deg + gb[2] + sigma * n[2] + 0.3 * amp * math.sin(2.0 * ph + 0.4)

    qw, qx, qy, qz = s.qw, s.qx, s.qy, s.qz
    fx, fy, fz = s.spec_force
    # R^T f (world -> body)
    bx = (1 - 2 * (qy * qy + qz * qz)) * fx + 2 * (qx * qy + qw * qz) * fy + 2 * (qx * qz - qw * qy) * fz
    by = 2 * (qx * qy - qw * qz) * fx + (1 - 2 * (qx * qx + qz * qz)) * fy + 2 * (qy * qz + qw * qx) * fz
    bz = 2 * (qx * qz + qw * qy) * fx + 2 * (qy * qz - qw * qx) * fy + (1 - 2 * (qx * qx + qy * qy)) * fz
    ab = noise.acc_bias
    sa = p.acc_noise_g
    return (
        gx,
        gy,
        gz,
        bx / GRAVITY + ab[0] + sa * n[3],
        by / GRAVITY + ab[1] + sa * n[4],
        bz / GRAVITY + ab[2] + sa * n[5],
    )


def euler_deg(s: BodyState) -> tuple[float, float, float]:
    """Roll, pitch, yaw (deg, ZYX convention, pitch positive nose *down* as about +y)."""
    qw, qx, qy, qz = s.qw, s.qx, s.qy, s.qz
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    sinp = max(-1.0, min(1.0, 2 * (qw * qy - qz * qx)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)
