"""Headless flights: ``FlightRunner`` flying a ``SimCrazyflie`` in lock step, as fast as the machine goes.

The runner sees a Crazyflie through three interfaces (flight/runner.py); here each is the simulator:

- ``LockstepClock`` is the runner's clock: ``sleep(s)`` steps the simulator by ``s`` (1 kHz ticks) and
  ``now()`` is the simulator's time. While it steps, a motion-capture model sends the true position plus
  white noise (σ ``MocapModel.noise_m`` per axis) as ``extpos`` every ``1000 / rate_hz`` ticks, as a
  motion-capture room streams to a real Crazyflie; the flight's measured position is that reading
  (sample and hold), which is what the authors' position CSVs record.
- ``SimCommander`` sends the runner's high-level commands to the simulated commander; a refused command
  (a non-zero error code) raises, so the runner lands and marks the run failed.
- ``SimTelemetry`` answers each poll with one sample of the log preset's variables, read from the
  simulated firmware at that tick: a log block at the runner's polling rate (100 Hz), with no radio
  delay or loss.

Nothing here sleeps on the wall clock, so a flight with a given seed is the same flight on any machine,
whatever its load. The noise stream is ``numpy.random.default_rng([seed, MOCAP_STREAM])``: one stream per
noise source, derived from the seed, so two controllers flown with one seed meet the same noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.sim_time import TICK_S
from groundstation.flight.runner import FlightRunner
from groundstation.flight.sequence import Sequence
from groundstation.flight.trace import FlightTrace
from groundstation.telemetry.log_config import load_preset
from groundstation.telemetry.session import MergedSample
from neurocf_common.errors import UserFacingError

BOOT_S = 0.5  # the supervisor arms (auto-arm) and allows flight
MOCAP_STREAM = 1  # the motion-capture noise's stream id, beside the seed


@dataclass(frozen=True)
class MocapModel:
    """A motion-capture room: its frame rate and its per-axis position noise (σ, metres)."""

    rate_hz: int = 100
    noise_m: float = 0.0002


DEFAULT_MOCAP = MocapModel()


class LockstepClock:
    """The runner's clock over the simulator, with the motion-capture room stepping along."""

    def __init__(self, cf: SimCrazyflie, mocap: MocapModel | None, seed: int) -> None:
        self.cf = cf
        self.mocap = mocap
        self._every = 0 if mocap is None else max(1, round(1000 / mocap.rate_hz))
        self._rng = np.random.default_rng([seed, MOCAP_STREAM])
        self.reading: tuple[float, float, float] | None = None

    def now(self) -> float:
        return self.cf.time_s

    def sleep(self, seconds: float) -> None:
        end = self.cf.time_s + seconds
        while self.cf.time_s + TICK_S <= end + 1e-9:
            self.cf.step()
            if self._every and self.cf.tick % self._every == 0:
                true = self.cf.true_state().position
                x, y, z = (float(v) for v in np.asarray(true) + self._rng.normal(0.0, self.mocap.noise_m, 3))
                self.cf.extpos(x, y, z)
                self.reading = (x, y, z)

    def position(self) -> tuple[float, float, float] | None:
        """The last motion-capture reading (the runner's position feed)."""
        return self.reading


class SimCommander:
    """The runner's Commander over the simulated high-level commander (absolute positions)."""

    def __init__(self, cf: SimCrazyflie) -> None:
        self.cf = cf

    @staticmethod
    def _check(code: int, what: str) -> None:
        if code != 0:
            raise UserFacingError(f"the simulated Crazyflie refused the {what} (error code {code})")

    def takeoff(self, absolute_height_m: float, duration_s: float) -> None:
        self._check(self.cf.hl_takeoff(absolute_height_m, duration_s), "take-off")

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None:
        self._check(self.cf.hl_go_to(x, y, z, yaw, duration_s), "go_to")

    def land(self, absolute_height_m: float, duration_s: float) -> None:
        self._check(self.cf.hl_land(absolute_height_m, duration_s), "landing")

    def stop(self) -> None:
        self.cf.hl_stop()


class SimTelemetry:
    """The runner's Telemetry: one sample of ``names`` per poll, read from the simulated firmware."""

    def __init__(self, cf: SimCrazyflie, names: list[str]) -> None:
        self.cf = cf
        self._variables = []
        for name in names:
            try:
                self._variables.append((name, cf.variables.find_log(name)))
            except KeyError:
                continue  # optional in the preset; a firmware without it logs nothing for it

    def poll(self) -> tuple[list[MergedSample], list[object]]:
        time_ms = int(round(self.cf.time_s * 1000))
        with self.cf.lock:
            values = {name: float(var.get()) for name, var in self._variables}
        return [MergedSample(time_ms, values, {name: time_ms for name in values})], []


def log_names(preset: str = "flight") -> list[str]:
    """The variables of a log preset (groundstation/presets/logs), in its order."""
    return [variable.name for variable in load_preset(preset).variables]


def fly_sequence(
    cf: SimCrazyflie,
    sequence: Sequence,
    controller: str,
    seed: int,
    mocap: MocapModel | None = DEFAULT_MOCAP,
    log_preset: str = "flight",
) -> FlightTrace:
    """One repetition of ``sequence`` on ``cf`` (booted here), with ``controller`` "snn" or "pid".

    With "snn" the patch's switch ``snn_ctl.enable`` is set before the take-off, so the SNN flies roll
    and pitch from the moment the motors spin (after ``recoverN`` good replies), as ``fly`` does."""
    if controller not in ("snn", "pid"):
        raise UserFacingError(f"controller must be 'snn' or 'pid', not {controller!r}")
    clock = LockstepClock(cf, mocap, seed)
    clock.sleep(BOOT_S)
    if controller == "snn":
        if cf.patch is None:
            raise UserFacingError("this simulated Crazyflie carries no SNN deck: it cannot fly the SNN")
        cf.variables.find_param("snn_ctl.enable").set(1)
    feed = clock.position if mocap is not None else None
    runner = FlightRunner(sequence, SimCommander(cf), SimTelemetry(cf, log_names(log_preset)), clock, feed)
    return runner.fly(controller)


def snn_share_airborne(trace: FlightTrace, airborne_m: float = 0.05) -> float | None:
    """The part of the airborne samples in which the SNN drove roll and pitch (``snn_link.active`` = 3)."""
    if "snn_link.active" not in trace.columns:
        return None
    z = trace.column("z")
    airborne = np.isfinite(z) & (z > airborne_m)
    if not airborne.any():
        return 0.0
    return float(np.mean(trace.columns["snn_link.active"][airborne] == 3))
