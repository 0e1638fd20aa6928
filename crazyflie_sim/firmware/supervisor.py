"""``supervisor.c`` and ``supervisor_state_machine.c`` (2026.08), run at 25 Hz from the stabilizer loop.

Conditions each update: armed; is flying (some motor above idle within the last 2 s); is tumbled (acc.z
< 0.5 g for over 1 s, or < -0.2 g for over 0.1 s; free fall resets the timer); commander watchdog warning
(setpoint older than 500 ms) and timeout (2000 ms); emergency stop (a request, the ``stabilizer.stop``
parameter, or an emergency-stop watchdog that was notified once and then not for 1 s); crashed; pre-flight
timeout (30 s ready without flying); landing timeout (3 s landed).

The state machine below picks the first transition whose triggers fire and whose blockers do not;
"all"/"any" combine the trigger bits that must be set with the negated bits that must be clear. Motors may
run in Arming, ReadyToFly, Flying, WarningLevelOut and Landed; WarningLevelOut levels the attitude and keeps
z; any other state replaces the setpoint by the null setpoint. Auto-arming (the cf2 default,
``CONFIG_MOTORS_REQUIRE_ARMING`` off) arms on PreFlChecksPassed.
"""

from __future__ import annotations

from crazyflie_sim.firmware.setpoint import MODE_ABS, MODE_DISABLE, MODE_VELOCITY, Setpoint

NOT_INITIALIZED, PRE_FLIGHT_NOT_PASSED, PRE_FLIGHT_PASSED, ARMING, READY_TO_FLY, FLYING, LANDED, RESET = (
    range(8)
)
WARNING_LEVEL_OUT, EXCEPT_FREE_FALL, LOCKED, CRASHED = range(8, 12)
STATE_NAMES = (
    "Not initialized", "Pre-flight checks not passed", "Pre-flight checks passed", "Arming", "Ready to fly",
    "Flying", "Landed", "Reset", "Warning, level out", "Exception, free fall", "Locked", "Crashed",
)  # fmt: skip

ARMED, IS_FLYING, IS_TUMBLED, WDT_WARNING, WDT_TIMEOUT, EMERGENCY_STOP, IS_CRASHED = (
    1 << i for i in range(7)
)
PREFLIGHT_TIMEOUT, LANDING_TIMEOUT, DECK_FAULT, RPM_AT_ARMING_VALID, SPINUP_TIMEOUT = (
    1 << i for i in range(7, 12)
)
NONE = 0
ALWAYS, NEVER, ALL, ANY = "always", "never", "all", "any"

# state -> [(new state, triggers, negated triggers, trigger combiner, blockers, negated blockers, combiner)]
TRANSITIONS: dict[int, list[tuple[int, int, int, str, int, int, str]]] = {
    NOT_INITIALIZED: [(PRE_FLIGHT_NOT_PASSED, NONE, NONE, ALWAYS, NONE, NONE, NEVER)],
    PRE_FLIGHT_NOT_PASSED: [
        (EXCEPT_FREE_FALL, EMERGENCY_STOP, NONE, ANY, NONE, NONE, NEVER),
        (PRE_FLIGHT_PASSED, NONE, NONE, ALWAYS, IS_TUMBLED | DECK_FAULT, NONE, ANY),
    ],
    PRE_FLIGHT_PASSED: [
        (EXCEPT_FREE_FALL, EMERGENCY_STOP, NONE, ANY, NONE, NONE, NEVER),
        (PRE_FLIGHT_NOT_PASSED, IS_TUMBLED | DECK_FAULT, NONE, ANY, NONE, NONE, NEVER),
        (ARMING, ARMED, NONE, ALL, IS_TUMBLED, NONE, ANY),
    ],
    ARMING: [
        (EXCEPT_FREE_FALL, EMERGENCY_STOP, NONE, ANY, NONE, NONE, NEVER),
        (PRE_FLIGHT_NOT_PASSED, IS_TUMBLED | SPINUP_TIMEOUT, ARMED, ANY, NONE, NONE, NEVER),
        (READY_TO_FLY, RPM_AT_ARMING_VALID, NONE, ALL, NONE, NONE, NEVER),
    ],
    READY_TO_FLY: [
        (EXCEPT_FREE_FALL, EMERGENCY_STOP, NONE, ANY, NONE, NONE, NEVER),
        (PRE_FLIGHT_NOT_PASSED, IS_TUMBLED | PREFLIGHT_TIMEOUT | DECK_FAULT, ARMED, ANY, NONE, NONE, NEVER),
        (FLYING, IS_FLYING, NONE, ALL, NONE, NONE, NEVER),
    ],
    FLYING: [
        (EXCEPT_FREE_FALL, WDT_TIMEOUT | EMERGENCY_STOP | DECK_FAULT, NONE, ANY, NONE, NONE, NEVER),
        (CRASHED, IS_TUMBLED, NONE, ANY, NONE, NONE, NEVER),
        (RESET, NONE, ARMED, ALL, NONE, NONE, NEVER),
        (WARNING_LEVEL_OUT, WDT_WARNING, NONE, ALL, NONE, NONE, NEVER),
        (LANDED, NONE, IS_FLYING, ALL, NONE, NONE, NEVER),
    ],
    LANDED: [
        (RESET, LANDING_TIMEOUT, ARMED, ANY, NONE, NONE, NEVER),
        (FLYING, IS_FLYING, NONE, ALL, NONE, NONE, NEVER),
    ],
    RESET: [(PRE_FLIGHT_NOT_PASSED, NONE, NONE, ALWAYS, NONE, NONE, NEVER)],
    WARNING_LEVEL_OUT: [
        (
            EXCEPT_FREE_FALL,
            WDT_TIMEOUT | IS_TUMBLED | EMERGENCY_STOP | DECK_FAULT,
            NONE,
            ANY,
            NONE,
            NONE,
            NEVER,
        ),
        (FLYING, NONE, WDT_WARNING | WDT_TIMEOUT, ALL, NONE, NONE, NEVER),
    ],
    EXCEPT_FREE_FALL: [(LOCKED, NONE, NONE, ALWAYS, NONE, NONE, NEVER)],
    LOCKED: [],
    CRASHED: [
        (PRE_FLIGHT_NOT_PASSED, NONE, IS_CRASHED | IS_TUMBLED, ALL, NONE, NONE, NEVER),
        (LOCKED, EMERGENCY_STOP, NONE, ALL, NONE, NONE, NEVER),
    ],
}
MOTORS_ALLOWED = (ARMING, READY_TO_FLY, FLYING, WARNING_LEVEL_OUT, LANDED)
SETPOINT_PASSES = (ARMING, READY_TO_FLY, LANDED, FLYING)  # states whose override leaves the setpoint alone
CAN_FLY = (READY_TO_FLY, FLYING, WARNING_LEVEL_OUT, LANDED)

SUPERVISOR_TICKS = 40  # RATE_SUPERVISOR 25 Hz
WDT_STABILIZE_MS = 500
WDT_SHUTDOWN_MS = 2000
ESTOP_WATCHDOG_MS = 1000
IS_FLYING_HYSTERESIS_MS = 2000
PREFLIGHT_TIMEOUT_MS = 30000
LANDING_TIMEOUT_MS = 3000
ARMING_SPINUP_TIMEOUT_MS = 2000
TILT_ACC_Z, TILT_TIME_MS = 0.5, 1000
UPSIDE_DOWN_ACC_Z, UPSIDE_DOWN_TIME_MS = -0.2, 100


def _combine(bits: int, mask: int, negated: int, combiner: str) -> bool:
    if combiner == ALWAYS:
        return True
    if combiner == NEVER:
        return False
    if combiner == ALL:
        return (bits & mask) == mask and (~bits & negated) == negated
    return (bits & mask) != 0 or (~bits & negated) != 0


def next_state(state: int, conditions: int) -> int:
    for new, trig, ntrig, tcomb, block, nblock, bcomb in TRANSITIONS[state]:
        if _combine(conditions, trig, ntrig, tcomb) and not _combine(conditions, block, nblock, bcomb):
            return new
    return state


class Supervisor:
    def __init__(self, auto_arm: bool = True) -> None:
        self.auto_arm = auto_arm
        self.state = NOT_INITIALIZED
        self.armed = False
        self.crashed = False
        self.is_tumbled = False
        self.emergency_stop = False  # latched by an emergency-stop request
        self.param_stop = 0  # the stabilizer.stop parameter
        self.estop_watchdog_ms: int | None = None  # last emergency-stop watchdog notification
        self.conditions = 0
        self.tumble_start_ms = 0
        self.latest_thrust_ms = 0
        self.latest_arming_ms = 0
        self.latest_landing_ms = 0
        self.spinup_start_ms = 0
        self.transitions: list[tuple[int, int, int]] = []  # (tick ms, from, to) for logs and tests

    @property
    def can_fly(self) -> bool:
        return self.state in CAN_FLY

    @property
    def is_flying(self) -> bool:
        return self.state in (FLYING, WARNING_LEVEL_OUT)

    @property
    def motors_allowed(self) -> bool:
        return self.state in MOTORS_ALLOWED

    def request_arming(self, arm: bool) -> bool:
        """``supervisorRequestArming``: arming only from PreFlChecksPassed."""
        if arm == self.armed:
            return True
        if arm and self.state != PRE_FLIGHT_PASSED:
            return False
        self.armed = arm
        return True

    def request_crash_recovery(self, recover: bool) -> bool:
        if recover and not self.crashed:
            return True
        if recover and self.crashed and not self.is_tumbled:
            self.crashed = False
            return True
        if not recover:
            self.crashed = True
            return True
        return False

    def _tumbled(self, acc: tuple[float, float, float], now: int) -> bool:
        ax, ay, az = acc
        if abs(ax) < 0.1 and abs(ay) < 0.1 and abs(az) < 0.1:  # free fall
            self.tumble_start_ms = 0
        if az < TILT_ACC_Z:
            if self.tumble_start_ms == 0:
                self.tumble_start_ms = now
            tumbled_for = now - self.tumble_start_ms
            if az < UPSIDE_DOWN_ACC_Z and tumbled_for > UPSIDE_DOWN_TIME_MS:
                return True
            return tumbled_for > TILT_TIME_MS
        self.tumble_start_ms = 0
        return False

    def update(self, now: int, acc: tuple[float, float, float], setpoint_ms: int, any_motor_on: bool) -> None:
        """One 25 Hz update at tick ``now`` (ms)."""
        c = 0
        if self.armed:
            c |= ARMED
        if any_motor_on:
            self.latest_thrust_ms = now
        if self.latest_thrust_ms and now - self.latest_thrust_ms < IS_FLYING_HYSTERESIS_MS:
            c |= IS_FLYING
        if self._tumbled(acc, now):
            c |= IS_TUMBLED
        age = now - setpoint_ms
        if age > WDT_STABILIZE_MS:
            c |= WDT_WARNING
        if age > WDT_SHUTDOWN_MS:
            c |= WDT_TIMEOUT
        watchdog_expired = (
            self.estop_watchdog_ms is not None and now >= self.estop_watchdog_ms + ESTOP_WATCHDOG_MS
        )
        if self.emergency_stop or self.param_stop or watchdog_expired:
            c |= EMERGENCY_STOP
        if self.crashed:
            c |= IS_CRASHED
        if self.state == READY_TO_FLY and now - self.latest_arming_ms > PREFLIGHT_TIMEOUT_MS:
            c |= PREFLIGHT_TIMEOUT
        if self.latest_landing_ms and now - self.latest_landing_ms > LANDING_TIMEOUT_MS:
            c |= LANDING_TIMEOUT
        c |= RPM_AT_ARMING_VALID  # brushed motors: no RPM check
        if (
            self.state == ARMING
            and self.spinup_start_ms
            and now - self.spinup_start_ms > ARMING_SPINUP_TIMEOUT_MS
        ):
            c |= SPINUP_TIMEOUT
        new = next_state(self.state, c)
        if new != self.state:
            previous, self.state = self.state, new
            self.transitions.append((now, previous, new))
            self._post_transition(new, now)
        self.conditions = c
        self.is_tumbled = bool(c & IS_TUMBLED)

    def _post_transition(self, new: int, now: int) -> None:
        self.spinup_start_ms = now if new == ARMING else 0
        if new == READY_TO_FLY:
            self.latest_arming_ms = now
        if new == LANDED:
            self.latest_landing_ms = now
        if new == CRASHED:
            self.request_crash_recovery(False)
        if new not in MOTORS_ALLOWED:
            self.armed = False
        if self.auto_arm and new == PRE_FLIGHT_PASSED:
            self.armed = True

    def override(self, sp: Setpoint) -> Setpoint:
        """``supervisorOverrideSetpoint``."""
        if self.state in SETPOINT_PASSES:
            return sp
        if self.state == WARNING_LEVEL_OUT:
            return Setpoint(
                timestamp_ms=sp.timestamp_ms,
                mode_x=MODE_DISABLE,
                mode_y=MODE_DISABLE,
                mode_z=sp.mode_z,
                mode_roll=MODE_ABS,
                mode_pitch=MODE_ABS,
                mode_yaw=MODE_VELOCITY,
                z=sp.z,
                vz=sp.vz,
                thrust=sp.thrust,
            )
        return Setpoint(timestamp_ms=sp.timestamp_ms)

    def info_bitfield(self, hl_flying: bool, hl_finished: bool, hl_disabled: bool) -> int:
        bits = 0
        if self.state == PRE_FLIGHT_PASSED:
            bits |= 0x0001
        if self.armed:
            bits |= 0x0002
        if self.auto_arm:
            bits |= 0x0004
        if self.can_fly:
            bits |= 0x0008
        if self.is_flying:
            bits |= 0x0010
        if self.is_tumbled:
            bits |= 0x0020
        if self.state == LOCKED:
            bits |= 0x0040
        if self.crashed:
            bits |= 0x0080
        if hl_flying:
            bits |= 0x0100
        if hl_finished:
            bits |= 0x0200
        if hl_disabled:
            bits |= 0x0400
        return bits
