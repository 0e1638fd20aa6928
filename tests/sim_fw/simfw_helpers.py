"""Shared flying helpers for the sim-fw tests (headless, lock-step)."""

from __future__ import annotations

import numpy as np

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig


class Flight:
    """Steps a SimCrazyflie, feeding motion-capture-like extpos at 100 Hz, and records the true state."""

    def __init__(self, cf: SimCrazyflie, mocap_noise_m: float = 0.0002, extpos: bool = True) -> None:
        self.cf = cf
        self.extpos = extpos
        self.rng = np.random.default_rng(cf.seed + 1000)
        self.mocap_noise = mocap_noise_m
        self.rows: list[tuple[float, ...]] = []

    def run(self, seconds: float) -> None:
        cf = self.cf
        for _ in range(int(round(seconds * 1000))):
            cf.step()
            if cf.tick % 10 == 0:
                s = cf.true_state()
                if self.extpos:
                    noise = self.rng.normal(0.0, self.mocap_noise, 3)
                    cf.extpos(s.position[0] + noise[0], s.position[1] + noise[1], s.position[2] + noise[2])
                self.rows.append((cf.time_s, *s.position, *s.attitude_deg))

    def array(self) -> np.ndarray:
        """Columns: t, x, y, z, roll, pitch, yaw."""
        return np.asarray(self.rows)

    def position(self) -> tuple[float, float, float]:
        return self.cf.true_state().position


def take_off(flight: Flight, height: float = 1.0, duration: float = 2.0, settle: float = 3.0) -> None:
    flight.run(0.5)  # boot: the supervisor arms (auto-arm) and allows flight
    assert flight.cf.hl_takeoff(height, duration) == 0
    flight.run(duration + settle)


def paper_position_step(seed: int = 0, config: SimConfig | None = None) -> dict[str, float]:
    """The scripted test of the paper's flights; metrics defined as in /work/shared/data/README.md.
    Default airframe: the paper's, with its Teensy deck (35 g)."""
    cf = SimCrazyflie(config or SimConfig(teensy_deck=True), seed=seed)
    flight = Flight(cf)
    take_off(flight, 1.0, 2.0, 3.0)
    t_go = cf.time_s
    assert cf.hl_go_to(0.5, 0.0, 1.0, 0.0, 2.0) == 0
    flight.run(10.0)
    t_back = cf.time_s
    assert cf.hl_go_to(0.0, 0.0, 1.0, 0.0, 2.0) == 0
    flight.run(4.0)
    assert cf.hl_land(0.0, 2.0) == 0
    flight.run(4.0)
    a = flight.array()
    t, x, y = a[:, 0], a[:, 1], a[:, 2]
    after = t > t_go
    i45 = int(np.argmax(after & (x >= 0.45)))
    i50 = int(np.argmax(after & (x >= 0.5)))
    during = after & (t < t_back)
    hold = (t >= t[i50] + 2.0) & (t < t_back)
    return {
        "rise_s": float(t[i45] - t_go),
        "overshoot_mm": float((x[during].max() - 0.5) * 1000),
        "hold_rms_x_mm": float(np.sqrt(np.mean((x[hold] - 0.5) ** 2)) * 1000),
        "hold_rms_y_mm": float(np.sqrt(np.mean(y[hold] ** 2)) * 1000),
        "final_z": float(a[-1, 3]),
        "final_xy_err": float(np.hypot(a[-1, 1], a[-1, 2])),
    }
