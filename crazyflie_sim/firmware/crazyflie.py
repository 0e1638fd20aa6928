"""One simulated Crazyflie: the firmware's 1 kHz stabilizer loop around the physics.

Per 1 ms tick, in the order of ``stabilizer.c`` (2026.08)::

    with the firmware patch, every 20 ms first: its link-loss failsafe task (``_failsafe_tick``)
    IMU sample -> 2-pole low-pass (gyro 80 Hz, accelerometer 30 Hz), the ``gyro.*``/``acc.*`` values
    estimator: attitude every 2 ms, position and velocity every 10 ms
    high-level commander every 10 ms (only while the supervisor allows flight) -> commander slot
    setpoint from the commander slot (the null setpoint while flight is not allowed)
    supervisor every 40 ms (25 Hz), then its setpoint override
    PID controller (position 100 Hz, attitude and rate 500 Hz) -> legacy mixer -> cap -> motors
    (all motors 0 unless the supervisor allows them to run)
    µSD card: a record every 1000/f ticks while logging
    physics: 1 ms

Thread safety: cflib's thread (through the CRTP responder) calls the command methods while a runner
thread calls ``step``; one re-entrant lock (``self.lock``) guards both, held for one tick at a time by
``step`` and for the duration of each command. Log and parameter getters in ``variables`` read plain
attributes; callers that need a consistent block of values hold ``lock`` while reading them.

Units and conventions of the command methods follow the firmware's decoders: ``setpoint_rpyt`` takes the
CRTP packet's values (cflib has already negated pitch; the firmware negates the yaw rate), the generic
setpoints take the non-legacy packet values (yaw rate positive counter-clockwise), the high-level commands
take yaw in radians (as cflib's ``HighLevelCommander``), ``setpoint_position`` yaw in degrees.

The radio link: the CRTP link (``crazyflie_sim/crtp/``) calls ``radio_packet_received`` whenever a
packet from the ground reaches the Crazyflie (the firmware's ``lastPacketTick``: cflib's radio polls,
empty or not, the UDP client's packets). ``radio_connected`` is then ``crtpIsConnected()``: a packet within
the last 1000 ms, counted from boot when none has arrived (the firmware's ``lastPacketTick`` starts at
0), so a headless simulator driven by direct calls has no radio link after its first second, as a
Crazyflie flying an onboard sequence has none.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crazyflie_sim.firmware import supervisor as sv
from crazyflie_sim.firmware.commander import (
    PRIORITY_CRTP,
    PRIORITY_DISABLE,
    PRIORITY_HIGHLEVEL,
    Commander,
)
from crazyflie_sim.firmware.controller import PidController
from crazyflie_sim.firmware.estimator import Estimator
from crazyflie_sim.firmware.filters import Lpf2p3
from crazyflie_sim.firmware.mixer import cap, legacy_mix
from crazyflie_sim.firmware.patch import SnnPatch
from crazyflie_sim.firmware.planner import DISABLED, FLYING, LANDING
from crazyflie_sim.firmware.rate_stage import RateGains, RateStage, StockPidRateStage
from crazyflie_sim.firmware.setpoint import MODE_ABS, MODE_VELOCITY, Setpoint
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.firmware.supervisor import Supervisor
from crazyflie_sim.firmware.usd import UsdCard
from crazyflie_sim.firmware.variable_table import CONTROLLER_PID, ESTIMATOR_KALMAN, build_tables
from crazyflie_sim.patch_c.failsafe import RADIO_ACTIVITY_TIMEOUT_S
from crazyflie_sim.patch_c.failsafe import TICK_MS as FAILSAFE_TICK_MS
from crazyflie_sim.physics import (
    BodyState,
    Disturbance,
    ImuNoise,
    euler_deg,
    motor_ratio,
    sample_imu,
    step_body,
)

TICK_S = 0.001
GYRO_LPF_HZ = 80.0
ACC_LPF_HZ = 30.0
RPYT_MIN_THRUST = 1000
RPYT_MAX_THRUST = 60000
EBUSY = 16
EINVAL = 22
NULL_SETPOINT = Setpoint()
BATTERY_FULL_V, BATTERY_EMPTY_V = 4.2, 3.0

BOOT_BANNER = (
    "SYS: ----------------------------",
    "SYS: Crazyflie 2.1 is up and running! (simulated, neuro-crazyflie)",
    "SYS: Firmware behaviour of crazyflie-firmware 2026.08 (PID controller, Kalman-like estimator)",
    "SYS: I am 0x{cpu:024X} and I have 1024KB of flash!",
    "CFGBLK: v1, verification [OK]",
    "IMU: BMI088 (simulated) [OK]",
    "ESTIMATOR: Using Kalman (2) estimator",
    "CONTROLLER: Using PID (1) controller",
    "MTR-DRV: Using brushed motor driver",
    "SUP: {arming}",
    "SYS: Free heap: 20000 bytes",
)


@dataclass(frozen=True)
class TrueState:
    """Ground truth for tests: world position (m), velocity (m/s), attitude (deg, roll/pitch/yaw about the
    body x/y/z axes: pitch positive nose *down*), body rates (deg/s), motor thrusts (N)."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    attitude_deg: tuple[float, float, float]
    rates_dps: tuple[float, float, float]
    motor_thrust_n: tuple[float, float, float, float]
    on_ground: bool


class SimCrazyflie:
    def __init__(self, config: SimConfig | None = None, seed: int = 0) -> None:
        self.config = config or SimConfig()
        self.seed = seed
        self.lock = threading.RLock()
        imu_seq, est_seq, id_seq, air_seq = np.random.SeedSequence(seed).spawn(4)
        self.physics = self.config.physics()
        self.body = BodyState(vbat=self.physics.battery_rest_v, battery_rest_v=self.physics.battery_rest_v)
        self.noise = ImuNoise(self.physics, np.random.default_rng(imu_seq))
        self.disturbance = Disturbance()
        self._air_rng = np.random.default_rng(air_seq)
        self._air_normals: list[list[float]] = []
        self.cpu_id = tuple(int(x) for x in np.random.default_rng(id_seq).integers(0, 2**32, 3))
        self._gyro_lpf = Lpf2p3(1000.0, GYRO_LPF_HZ)
        self._acc_lpf = Lpf2p3(1000.0, ACC_LPF_HZ, (0.0, 0.0, 1.0))  # at rest on the floor: 1 g up
        self.gyro = (0.0, 0.0, 0.0)
        self.acc = (0.0, 0.0, 1.0)
        self.rate_gains = RateGains()
        self.stock_rate_stage = StockPidRateStage(self.rate_gains)
        # the firmware patch (bcTeensy driver and rate hook) is flashed when the deck is mounted
        self.patch = (
            SnnPatch(self.stock_rate_stage, self.appchannel_send) if self.config.teensy_deck else None
        )
        self.controller = PidController(self.patch or self.stock_rate_stage)
        self.commander = Commander()
        self.supervisor = Supervisor(auto_arm=self.config.auto_arm)
        self.estimator = Estimator(
            np.random.default_rng(est_seq),
            self.config.position_noise_m,
            self.config.velocity_noise_mps,
            self.config.attitude_noise_deg,
            self.config.velocity_lag_s,
        )
        self.tick = 0
        self.active_setpoint = NULL_SETPOINT
        self.motor_requests = (0, 0, 0, 0)
        self.motor_commands = (0, 0, 0, 0)
        self.rpyt_thrust_locked = True
        # parameters that belong to no other object
        self.att_filter_enabled = False
        self.att_filter_cutoff = 15.0
        self.rate_filter_enabled = False
        self.rate_filter_cutoffs = [30.0, 30.0, 30.0]
        self.estimator_type = ESTIMATOR_KALMAN
        self.controller_type = CONTROLLER_PID
        self.en_high_level = 0
        self.idle_thrust = 0
        self.low_voltage = 3.2
        self.critical_low_voltage = 3.0
        self.force_arm = 0
        self._low_voltage_since: float | None = None
        self._console: list[str] = []
        self.last_radio_packet_s: float | None = None  # sim time of the newest packet from the ground
        self.appchannel_sink: Callable[[bytes], None] | None = None
        self.app: Callable[[bytes], bytes | None] | None = None  # the on-board app (None: none flashed)
        self.usd: UsdCard | None = None
        self.variables = build_tables(self)
        if self.config.usd_dir is not None:
            self.usd = UsdCard(Path(self.config.usd_dir), self.variables, self._print)
        for line in BOOT_BANNER:
            arming = "Auto-arming enabled" if self.config.auto_arm else "Arming required before flight"
            self._print(
                line.format(
                    cpu=(self.cpu_id[0] << 64) | (self.cpu_id[1] << 32) | self.cpu_id[2], arming=arming
                )
            )

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        return self.tick * TICK_S

    def step(self) -> None:
        """One 1 ms tick of the stabilizer loop and the physics (see the module docstring)."""
        with self.lock:
            self._step()

    def advance(self, seconds: float) -> None:
        for _ in range(int(round(seconds / TICK_S))):
            with self.lock:
                self._step()

    def _step(self) -> None:
        tick = self.tick
        t = tick * TICK_S
        body = self.body
        if self.patch is not None and tick % FAILSAFE_TICK_MS == 0:
            self._failsafe_tick(tick)
        gx, gy, gz, ax, ay, az = sample_imu(self.physics, body, self.noise, TICK_S)
        self.gyro = self._gyro_lpf.apply(gx, gy, gz)
        self.acc = self._acc_lpf.apply(ax, ay, az)

        est = self.estimator
        attitude_tick = tick % 2 == 0
        if attitude_tick:
            est.update_attitude(body)
        if tick % 10 == 0:
            est.update_position(body, t, 0.01)
            self._advance_turbulence()
        state = est.state

        sup = self.supervisor
        commander = self.commander
        can_fly = sup.state in sv.CAN_FLY
        if can_fly and tick % 10 == 0:
            hl = commander.high_level_setpoint(state, t)
            if hl is not None:
                commander.set_setpoint(hl, PRIORITY_HIGHLEVEL, tick)
        sp = commander.setpoint
        commander.last_state = state
        if not can_fly:  # stabilizer.c: a zeroed setpoint (its timestamp too) while flight is not allowed
            sp = NULL_SETPOINT
        if tick % sv.SUPERVISOR_TICKS == 0:
            sup.update(tick, self.acc, sp.timestamp_ms, any(self.motor_commands))
        if sup.state not in sv.SETPOINT_PASSES:
            sp = sup.override(sp)
        self.active_setpoint = sp

        thrust, roll, pitch, yaw = self.controller.update(sp, state, self.gyro, tick, t)
        if sup.state in sv.MOTORS_ALLOWED:
            self.motor_requests = legacy_mix(thrust, roll, pitch, yaw)
            self.motor_commands = cap(self.motor_requests, self.idle_thrust)
        else:
            self.motor_requests = (0, 0, 0, 0)
            self.motor_commands = (0, 0, 0, 0)

        if self.usd is not None and self.usd.should_log(tick):
            self.usd.record(tick * 1000)
        step_body(self.physics, body, self.motor_commands, self.disturbance, t, TICK_S)
        self.tick = tick + 1

    def _failsafe_tick(self, tick: int) -> None:
        """``snnSafeTick`` of the patch's driver: the C rule (``failsafe.py``) on this tick's inputs, and
        its landing through the same calls the firmware makes: relax the priority, then land to z = 0."""
        patch = self.patch
        # snnControllerCheck: the SNN lives in the PID's rate loop; another controller leaves it idle
        patch.link.note_controller(self.controller_in_force == CONTROLLER_PID)
        z = self.estimator.state.z
        land_ms = patch.params.land_ms
        action = patch.safe.step(
            land_ms, tick * 1000, self.radio_connected(), self.supervisor.is_flying, z, patch.params.safe_arm
        )
        if not action.land:
            return
        self.commander.relax_priority()
        refused = (
            self.commander.land(0.0, action.duration_s, None, tick * TICK_S)
            if self.supervisor.can_fly
            else EBUSY  # the high-level commander is blocked while flight is not allowed
        )
        # as the driver prints them: a NaN height as 0 cm, values kept in int range
        z_cm = int(z * 100.0) if -1.0e6 < z < 1.0e6 else 0
        duration_ms = int(action.duration_s * 1000.0) if action.duration_s < 1.0e6 else -1
        self._print(
            f"SNNDECK: radio link lost in flight: failsafe landing from {z_cm} cm over {duration_ms} ms "
            f"(landMs {land_ms}, error {refused})"
        )

    def radio_packet_received(self) -> None:
        """A radio packet from the ground reached the Crazyflie (called by the CRTP link's threads)."""
        self.last_radio_packet_s = self.time_s

    def radio_connected(self) -> bool:
        """``crtpIsConnected()``: a packet from the ground within the radio activity timeout (from boot when
        none has arrived, see the module docstring)."""
        last = self.last_radio_packet_s if self.last_radio_packet_s is not None else 0.0
        return self.time_s - last < RADIO_ACTIVITY_TIMEOUT_S

    def _advance_turbulence(self) -> None:
        turbulence = self.config.turbulence
        if not any(turbulence.std_n) and not any(turbulence.std_nm):
            return
        if not self._air_normals:
            self._air_normals = self._air_rng.standard_normal((1000, 6)).tolist()
        turbulence.advance(self.disturbance, self._air_normals.pop(), 0.01)

    def set_rate_stage(self, stage: RateStage | None) -> None:
        """Plug a rate stage in between the attitude loop and the mixer (None: the firmware's own again,
        the patch's hook when ``teensy_deck``, else the stock PID). A stage that wants the stock PID
        alongside uses ``self.stock_rate_stage`` (it carries the gains of the ``pid_rate.*``
        parameters); its state is reset so the switch starts clean. A simulated deck is connected to the
        patch with ``self.patch.attach(port)`` (crazyflie_sim/deck/bridge.py), not here."""
        with self.lock:
            new = (self.patch or self.stock_rate_stage) if stage is None else stage
            new.reset()
            self.controller.rate_stage = new

    # ------------------------------------------------------------------ setpoints (commander port)
    def _set(self, sp: Setpoint) -> None:
        values = (sp.x, sp.y, sp.z, sp.vx, sp.vy, sp.vz, sp.roll, sp.pitch, sp.yaw, sp.roll_rate,
                  sp.pitch_rate, sp.yaw_rate, sp.thrust)  # fmt: skip
        if not all(math.isfinite(v) for v in values):
            self._print("COMMANDER: setpoint with a non-finite value ignored")
            return
        self.commander.set_setpoint(sp, PRIORITY_CRTP, self.tick)

    def _finite(self, what: str, *values: float | None) -> bool:
        if all(v is None or math.isfinite(v) for v in values):
            return True
        self._print(f"{what}: non-finite value ignored")
        return False

    def setpoint_rpyt(self, roll_deg: float, pitch_deg: float, yawrate_dps: float, thrust: int) -> None:
        """``crtp_commander_rpyt.c`` (angle mode): the thrust stays locked until a 0-thrust setpoint."""
        with self.lock:
            if self.commander.priority == PRIORITY_DISABLE:
                self.rpyt_thrust_locked = True
            if thrust == 0:
                self.rpyt_thrust_locked = False
            value = (
                0.0
                if self.rpyt_thrust_locked or thrust < RPYT_MIN_THRUST
                else float(min(thrust, RPYT_MAX_THRUST))
            )
            self._set(
                Setpoint(
                    mode_roll=MODE_ABS,
                    mode_pitch=MODE_ABS,
                    mode_yaw=MODE_VELOCITY,
                    roll=float(roll_deg),
                    pitch=float(pitch_deg),
                    yaw_rate=-float(yawrate_dps),
                    thrust=value,
                )
            )

    def setpoint_velocity_world(self, vx: float, vy: float, vz: float, yawrate_dps: float) -> None:
        with self.lock:
            self._set(
                Setpoint(
                    mode_x=MODE_VELOCITY,
                    mode_y=MODE_VELOCITY,
                    mode_z=MODE_VELOCITY,
                    mode_yaw=MODE_VELOCITY,
                    vx=float(vx),
                    vy=float(vy),
                    vz=float(vz),
                    yaw_rate=float(yawrate_dps),
                )  # fmt: skip
            )

    def setpoint_hover(self, vx: float, vy: float, yawrate_dps: float, z: float) -> None:
        with self.lock:
            self._set(
                Setpoint(
                    mode_x=MODE_VELOCITY,
                    mode_y=MODE_VELOCITY,
                    mode_z=MODE_ABS,
                    mode_yaw=MODE_VELOCITY,
                    vx=float(vx),
                    vy=float(vy),
                    z=float(z),
                    yaw_rate=float(yawrate_dps),
                    velocity_body=True,
                )  # fmt: skip
            )

    def setpoint_position(self, x: float, y: float, z: float, yaw_deg: float) -> None:
        with self.lock:
            self._set(
                Setpoint(
                    mode_x=MODE_ABS,
                    mode_y=MODE_ABS,
                    mode_z=MODE_ABS,
                    mode_yaw=MODE_ABS,
                    x=float(x),
                    y=float(y),
                    z=float(z),
                    yaw=float(yaw_deg),
                )  # fmt: skip
            )

    def setpoint_zdistance(self, roll_deg: float, pitch_deg: float, yawrate_dps: float, z: float) -> None:
        """zDistance setpoint: absolute height, roll and pitch angles, yaw rate."""
        with self.lock:
            self._set(
                Setpoint(
                    mode_z=MODE_ABS,
                    mode_roll=MODE_ABS,
                    mode_pitch=MODE_ABS,
                    mode_yaw=MODE_VELOCITY,
                    z=float(z),
                    roll=float(roll_deg),
                    pitch=float(pitch_deg),
                    yaw_rate=float(yawrate_dps),
                )  # fmt: skip
            )

    def setpoint_manual(self, roll: float, pitch: float, yawrate_dps: float, thrust: int, rate: int) -> None:
        """Manual setpoint (packet values): roll/pitch in deg, or deg/s when ``rate``; thrust 0..65535."""
        with self.lock:
            mode = MODE_VELOCITY if rate else MODE_ABS
            angles = {} if rate else {"roll": float(roll), "pitch": float(pitch)}
            rates = {"roll_rate": float(roll), "pitch_rate": float(pitch)} if rate else {}
            self._set(
                Setpoint(
                    mode_roll=mode,
                    mode_pitch=mode,
                    mode_yaw=MODE_VELOCITY,
                    yaw_rate=float(yawrate_dps),
                    thrust=float(thrust),
                    **angles,
                    **rates,
                )  # fmt: skip
            )

    def setpoint_stop(self) -> None:
        """The generic "stop" setpoint: the null setpoint at CRTP priority (motors off)."""
        with self.lock:
            self._set(Setpoint())

    def notify_setpoint_stop(self, remain_valid_ms: int = 0) -> None:
        """Hand control back to the high-level commander (the argument is unused since firmware 2022)."""
        with self.lock:
            self.commander.relax_priority()

    # ------------------------------------------------------------------ high-level commander (yaw in rad)
    def hl_takeoff(self, height: float, duration_s: float, yaw: float | None = None) -> int:
        with self.lock:
            if not self._finite("HL takeoff", height, duration_s, yaw):
                return EINVAL
            if not self.supervisor.can_fly:
                return EBUSY
            return self.commander.takeoff(float(height), float(duration_s), yaw, self.time_s)

    def hl_land(self, height: float, duration_s: float, yaw: float | None = None) -> int:
        with self.lock:
            if not self._finite("HL land", height, duration_s, yaw):
                return EINVAL
            if not self.supervisor.can_fly:
                return EBUSY
            return self.commander.land(float(height), float(duration_s), yaw, self.time_s)

    def hl_go_to(
        self, x: float, y: float, z: float, yaw: float, duration_s: float, relative: bool = False
    ) -> int:
        with self.lock:
            if not self._finite("HL go_to", x, y, z, yaw, duration_s):
                return EINVAL
            if not self.supervisor.can_fly:
                return EBUSY
            return self.commander.go_to(
                (float(x), float(y), float(z)), float(yaw), float(duration_s), relative, self.time_s
            )

    def hl_stop(self) -> int:
        with self.lock:
            self.commander.stop()
            return 0

    # ------------------------------------------------------------------ localization, supervisor
    def extpos(self, x: float, y: float, z: float) -> None:
        with self.lock:
            if self._finite("LOC extpos", x, y, z):
                self.estimator.extpos(float(x), float(y), float(z), self.time_s)

    def extpose(self, x: float, y: float, z: float, qx: float, qy: float, qz: float, qw: float) -> None:
        with self.lock:
            if self._finite("LOC extpose", x, y, z, qx, qy, qz, qw):
                self.estimator.extpose(float(x), float(y), float(z), qx, qy, qz, qw, self.time_s)

    def request_arming(self, armed: bool) -> bool:
        with self.lock:
            return self.supervisor.request_arming(bool(armed))

    def request_crash_recovery(self) -> bool:
        with self.lock:
            return self.supervisor.request_crash_recovery(True)

    def emergency_stop(self) -> None:
        with self.lock:
            self.supervisor.emergency_stop = True

    def emergency_stop_watchdog(self) -> None:
        """Once notified, the notifications must keep coming (within 1 s) or the supervisor stops."""
        with self.lock:
            self.supervisor.estop_watchdog_ms = self.tick

    def supervisor_bitfield(self) -> int:
        with self.lock:
            return self.supervisor_info

    @property
    def supervisor_info(self) -> int:
        planner = self.commander.planner
        return self.supervisor.info_bitfield(
            hl_flying=planner.state in (FLYING, LANDING),
            hl_finished=planner.is_finished(self.time_s),
            hl_disabled=planner.state == DISABLED,
        )

    # ------------------------------------------------------------------ console, app channel
    def _print(self, line: str) -> None:
        self._console.append(line)

    def console_lines(self) -> list[str]:
        with self.lock:
            lines, self._console = self._console, []
            return lines

    def appchannel_receive(self, data: bytes) -> None:
        """Bytes from the ground (≤ 30 per packet) to the on-board app; its reply goes to the sink."""
        with self.lock:
            app = self.app
        if app is None:
            return
        reply = app(bytes(data))
        if reply:
            self.appchannel_send(reply)

    def appchannel_send(self, data: bytes) -> None:
        sink = self.appchannel_sink
        if sink is not None:
            sink(bytes(data))

    # ------------------------------------------------------------------ tests and disturbances
    def true_state(self) -> TrueState:
        with self.lock:
            b = self.body
            d = 57.29577951308232
            return TrueState(
                (b.px, b.py, b.pz),
                (b.vx, b.vy, b.vz),
                euler_deg(b),
                (b.wx * d, b.wy * d, b.wz * d),
                tuple(b.motor_thrust),  # type: ignore[arg-type]
                b.on_ground,
            )

    def set_disturbance(
        self,
        torque_nm: tuple[float, float, float] | None = None,
        gust_force_n: tuple[float, float, float] | None = None,
        gust_start_s: float | None = None,
        gust_duration_s: float | None = None,
        extra_mass_kg: float | None = None,
    ) -> None:
        """Change the disturbance; omitted arguments keep their value. A gust starts now unless
        ``gust_start_s`` (simulator time) is given."""
        with self.lock:
            d = self.disturbance
            if torque_nm is not None:
                d.torque_nm = tuple(float(v) for v in torque_nm)  # type: ignore[assignment]
            if gust_force_n is not None:
                d.gust_force_n = tuple(float(v) for v in gust_force_n)  # type: ignore[assignment]
                start = self.time_s if gust_start_s is None else float(gust_start_s)
                d.gust_start_s = start
                d.gust_end_s = start + (0.5 if gust_duration_s is None else float(gust_duration_s))
            if extra_mass_kg is not None:
                d.extra_mass_kg = float(extra_mass_kg)

    # ------------------------------------------------------------------ values for the tables
    def rate_terms(self, term: str, axis: int) -> float:
        out = self.controller.last_rate
        if out is None:
            return 0.0
        return {"p": out.pid_p, "i": out.pid_i, "d": out.pid_d}[term][axis]

    def rate_ff(self, axis: int) -> float:
        """``pid_rate.*_outFF`` = kff * desired rate (training.pid folds it into the output)."""
        desired = (self.controller.rate_roll, self.controller.rate_pitch, self.controller.rate_yaw)[axis]
        return self.rate_gains.get(("roll", "pitch", "yaw")[axis], "kff") * desired

    def motor_ratio(self, index: int) -> int:
        return motor_ratio(self.physics.propellers, self.motor_commands[index], self.body.vbat)

    def power_state(self) -> int:
        """``pm.state``: 0 on battery, 3 low power (below lowVoltage for 5 s)."""
        if self.body.vbat < self.low_voltage:
            if self._low_voltage_since is None:
                self._low_voltage_since = self.time_s
            if self.time_s - self._low_voltage_since > 5.0:
                return 3
        else:
            self._low_voltage_since = None
        return 0

    def battery_level(self) -> int:
        span = (self.body.battery_rest_v - BATTERY_EMPTY_V) / (BATTERY_FULL_V - BATTERY_EMPTY_V)
        return int(max(0.0, min(1.0, span)) * 100)

    # ------------------------------------------------------------------ parameter setters
    def set_reset_estimation(self, value: float | int) -> None:
        """``kalman.resetEstimation``: the estimator resets at once and the flag reads 0 again."""
        if int(value):
            with self.lock:
                self.estimator.reset(self.body)

    def set_estimator_type(self, value: float | int) -> None:
        if int(value) != ESTIMATOR_KALMAN:
            self._print(f"ESTIMATOR: only the Kalman-like estimator is simulated (asked for {int(value)})")
        self.estimator_type = int(value)

    @property
    def controller_in_force(self) -> int:
        """``controllerGetType()`` after auto-select (0 resolves to the PID in 2026.08's default build)."""
        return CONTROLLER_PID if self.controller_type == 0 else self.controller_type

    def set_controller_type(self, value: float | int) -> None:
        if int(value) not in (0, CONTROLLER_PID):
            self._print(f"CONTROLLER: only the PID controller is simulated (asked for {int(value)})")
        self.controller_type = int(value)
        if self.patch is not None:
            # the patch's rate hook lives in the PID controller: with another in force it is never called
            in_pid = self.controller_in_force == CONTROLLER_PID
            self.controller.rate_stage = self.patch if in_pid else self.stock_rate_stage

    def set_att_filter_enabled(self, value: float | int) -> None:
        self.att_filter_enabled = bool(int(value))
        self._apply_attitude_filters()

    def set_att_filter_cutoff(self, value: float | int) -> None:
        self.att_filter_cutoff = float(value)
        self._apply_attitude_filters()

    def _apply_attitude_filters(self) -> None:
        cutoff = self.att_filter_cutoff if self.att_filter_enabled else None
        with self.lock:
            for pid in (self.controller.roll, self.controller.pitch, self.controller.yaw):
                pid.set_filter(cutoff)

    def set_rate_filter_enabled(self, value: float | int) -> None:
        self.rate_filter_enabled = bool(int(value))
        self._apply_rate_filters()

    def set_rate_filter_cutoff(self, axis: int, value: float | int) -> None:
        self.rate_filter_cutoffs[axis] = float(value)
        self._apply_rate_filters()

    def _apply_rate_filters(self) -> None:
        with self.lock:
            for k, axis in enumerate(("roll", "pitch", "yaw")):
                cutoff = self.rate_filter_cutoffs[k] if self.rate_filter_enabled else None
                self.rate_gains.set_filter(axis, cutoff)

    def set_usd_logging(self, value: float | int) -> None:
        if self.usd is None:
            return
        with self.lock:  # never between a record and the next
            if int(value):
                self.usd.start()
            else:
                self.usd.stop()

    def close(self) -> None:
        """Stop µSD logging cleanly (the file gets its CRC trailer)."""
        with self.lock:
            if self.usd is not None:
                self.usd.stop()
