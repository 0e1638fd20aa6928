"""The flight runner's three interfaces over sim-fw's SimCrazyflie in lock-step: its clock is the
simulator's (``sleep`` steps it), the commander calls the high-level commander entry points the CRTP
commander service calls, and telemetry samples the firmware's log variables every 10 ms of simulated
time, as a 100 Hz cflib log block would deliver them (without the radio)."""

from __future__ import annotations

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.sim_time import SimClock, run_until
from groundstation.telemetry.session import MergedSample

LOGGED = (
    "stateEstimate.x",
    "stateEstimate.y",
    "stateEstimate.z",
    "stabilizer.roll",
    "stabilizer.pitch",
    "ctrltarget.x",
    "ctrltarget.y",
    "ctrltarget.z",
)
PERIOD_S = 0.01


class LockStepCrazyflie:
    def __init__(self, seed: int = 3) -> None:
        self.sim = SimCrazyflie(seed=seed)
        self._clock = SimClock(self.sim)
        self._variables = [self.sim.variables.find_log(name) for name in LOGGED]
        self._next_sample_s = 0.0
        self.telemetry_on = True
        self.calls: list[tuple[str, float, tuple]] = []  # (command, simulated time, arguments)
        self.truth: list[tuple[float, tuple[float, float, float], bool]] = []  # (t, position, motors on)
        self.on_step = None  # called with self after every sleep (a disturbance, a cancel)
        assert run_until(self.sim, lambda: self.sim.supervisor.can_fly, 3.0), "the simulator did not boot"

    # Clock
    def now(self) -> float:
        return self.sim.time_s

    def sleep(self, seconds: float) -> None:
        end = self.sim.time_s + max(seconds, 0.001)
        while self.sim.time_s < end - 1e-9:
            self._clock.sleep(0.001)
            state = self.sim.true_state()
            self.truth.append((self.sim.time_s, state.position, any(self.sim.motor_commands)))
        if self.on_step is not None:
            self.on_step(self)

    # Commander (yaw 0, absolute, as cflib's HighLevelCommander sends them)
    def takeoff(self, absolute_height_m: float, duration_s: float) -> None:
        self.calls.append(("takeoff", self.now(), (absolute_height_m, duration_s)))
        self.sim.hl_takeoff(absolute_height_m, duration_s, 0.0)

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None:
        self.calls.append(("go_to", self.now(), (x, y, z, duration_s)))
        self.sim.hl_go_to(x, y, z, yaw, duration_s, False)

    def land(self, absolute_height_m: float, duration_s: float) -> None:
        self.calls.append(("land", self.now(), (absolute_height_m, duration_s)))
        self.sim.hl_land(absolute_height_m, duration_s, 0.0)

    def stop(self) -> None:
        self.calls.append(("stop", self.now(), ()))
        self.sim.hl_stop()

    # Telemetry
    def poll(self):
        samples = []
        while self._next_sample_s <= self.now():
            if self.telemetry_on:
                values = {v.full_name: float(v.get()) for v in self._variables}
                samples.append(MergedSample(int(round(self._next_sample_s * 1000)), values, {}))
            self._next_sample_s += PERIOD_S
        return samples, []

    def kinds(self) -> list[str]:
        return [c[0] for c in self.calls]

    def time_of(self, kind: str, nth: int = -1) -> float:
        return [t for k, t, _ in self.calls if k == kind][nth]

    def height_at(self, t: float) -> float:
        return min(self.truth, key=lambda row: abs(row[0] - t))[1][2]
