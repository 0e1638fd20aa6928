"""The double-integrator benchmark plant and its conventional PD / PID, in the network's units.

Plant (one axis, position y = x₁, velocity x₂, step dt)::

    x(t+dt) = [[1, dt], [0, 1]]·x(t) + [dt²/2, dt]·(u(t) − g)        g: constant input disturbance

Conventional controller on the error e = r − y, the Crazyflie rate PID's form (D on the error, the clamp
on the integrated error)::

    P = Kp·e,   I = Ki·clamp(Σ e·dt, ±iLimit),   D = Kd·(e − e_prev)/dt,   u = P + I + D

The spiking network is the project's rate controller, whose scales are those of the Crazyflie (deg/s in,
command units out). The plant is mapped onto them by two constants, so the network, its initialisation
and its training are used unchanged::

    network error   e_net = C_IN·e          (C_IN = 400: 0.3 m of error -> 120 "deg/s")
    plant input     u     = C_OUT·term      (C_OUT = 1e-3: 4 m/s² -> 4000 command units)
    network gains   k' = K/(C_IN·C_OUT),  iLimit' = C_IN·iLimit

At rest with a PD, Kp·e_ss = g, so with Kp = 40 and g = 4 the position settles at y = −0.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from training.pid import PidGains

C_IN = 400.0
C_OUT = 1e-3
RATE_HZ = 500.0
DT = 1.0 / RATE_HZ


@dataclass(frozen=True)
class PlantGains:
    """Conventional controller gains in plant units (ki = 0: a PD)."""

    kp: float = 40.0
    ki: float = 40.0
    kd: float = 10.0
    i_limit: float = 0.25  # ki·iLimit = 10 > g = 4: the integral can cancel the disturbance

    def pd(self) -> PlantGains:
        return PlantGains(self.kp, 0.0, self.kd, self.i_limit)

    def network_gains(self) -> dict[str, PidGains]:
        """The same controller in the network's units, keyed by axis as ``init_from_pid`` expects."""
        scale = C_IN * C_OUT
        gains = PidGains(
            kp=self.kp / scale, ki=self.ki / scale, kd=self.kd / scale, i_limit=C_IN * self.i_limit
        )
        return {"roll": gains, "pitch": gains, "yaw": gains}


def plant_step(state: np.ndarray, u: np.ndarray, disturbance: np.ndarray, dt: float = DT) -> np.ndarray:
    """One step of the double integrator for a batch: state [B, 2], u and disturbance [B]."""
    accel = u - disturbance
    position = state[:, 0] + dt * state[:, 1] + 0.5 * dt * dt * accel
    velocity = state[:, 1] + dt * accel
    return np.stack([position, velocity], axis=1)


@dataclass(frozen=True)
class PidPlantState:
    integral: np.ndarray  # [B] Σ e·dt, clamped
    prev_error: np.ndarray  # [B]


def conventional_terms(
    gains: PlantGains, state: PidPlantState, error: np.ndarray, dt: float = DT
) -> tuple[np.ndarray, PidPlantState]:
    """P, I, D [B, 3] in plant units for the error [B] (module docstring) and the new state."""
    integral = np.clip(state.integral + error * dt, -gains.i_limit, gains.i_limit)
    p = gains.kp * error
    i = gains.ki * integral
    d = gains.kd * (error - state.prev_error) / dt
    return np.stack([p, i, d], axis=1), PidPlantState(integral, error)


@dataclass(frozen=True)
class Episode:
    """Closed-loop runs of a batch: time-first position [T, B], setpoint [T, B], terms [T, B, 3] (plant
    units; the terms at step t are computed from the position before the plant step t)."""

    position: np.ndarray
    setpoint: np.ndarray
    terms: np.ndarray

    @property
    def error(self) -> np.ndarray:
        return self.setpoint - self.position


def simulate_conventional(
    gains: PlantGains,
    x0: np.ndarray,
    disturbance: np.ndarray,
    setpoint: np.ndarray,
    dt: float = DT,
) -> Episode:
    """The conventional controller in closed loop. x0 [B, 2], disturbance [B], setpoint [T, B].

    The previous error starts at the first error, so the D term has no kick at t = 0."""
    steps, batch = setpoint.shape
    state = np.array(x0, dtype=np.float64).reshape(batch, 2)
    error0 = setpoint[0] - state[:, 0]
    pid = PidPlantState(np.zeros(batch), error0)
    positions, terms = np.empty((steps, batch)), np.empty((steps, batch, 3))
    for t in range(steps):
        positions[t] = state[:, 0]
        terms[t], pid = conventional_terms(gains, pid, setpoint[t] - state[:, 0], dt)
        state = plant_step(state, terms[t].sum(axis=1), disturbance, dt)
    return Episode(positions, np.asarray(setpoint, dtype=np.float64), terms)


def teacher_episodes(
    gains: PlantGains, batch: int, steps: int, rng: np.random.Generator, dt: float = DT
) -> Episode:
    """Training runs of the conventional controller: random start (|y| ≤ 0.3, |v| ≤ 0.5), disturbance
    (|g| ≤ 6) and one setpoint step (|r| ≤ 0.2) at a random time, so every term sees varied input."""
    x0 = np.stack([rng.uniform(-0.3, 0.3, batch), rng.uniform(-0.5, 0.5, batch)], axis=1)
    disturbance = rng.uniform(-6.0, 6.0, batch)
    step_at = rng.integers(steps // 4, 3 * steps // 4, batch)
    level = rng.uniform(-0.2, 0.2, batch)
    setpoint = np.where(np.arange(steps)[:, None] >= step_at[None, :], level[None, :], 0.0)
    return simulate_conventional(gains, x0, disturbance, setpoint, dt)
