"""``commander.c`` and the setpoint side of ``crtp_commander_high_level.c`` (2026.08).

One setpoint slot with a priority. A setpoint is accepted when its priority is at least the current one
and is stamped with the tick it arrived (the supervisor's watchdog reads its age). Priorities: disabled 0,
lowest 1, high-level commander 2, CRTP (cflib's low-level setpoints) 3. A low-level setpoint above the
high-level priority stops the planner (idle, as ``crtpCommanderHighLevelStop``); ``notify_setpoint_stop``
relaxes the priority to "lowest" and tells the high-level commander the current state, so the planner can
take over again (take-off, go-to or land; until one comes, the idle planner's null setpoint stops the
motors).

Every 10 ms, while the supervisor allows flight, the high-level commander offers its goal as a setpoint
(position mode for x, y, z, absolute yaw); when the planner is idle it offers the null setpoint (motors
off), when disabled it offers nothing (the setpoint in the slot then ages).
"""

from __future__ import annotations

import math

from crazyflie_sim.firmware.planner import DISABLED, IDLE, Goal, Planner
from crazyflie_sim.firmware.setpoint import MODE_ABS, MODE_DISABLE, Setpoint, StateEstimate

PRIORITY_DISABLE = 0
PRIORITY_LOWEST = 1
PRIORITY_HIGHLEVEL = 2
PRIORITY_CRTP = 3
HL_TICKS = 10  # RATE_HL_COMMANDER 100 Hz


class Commander:
    def __init__(self) -> None:
        self.setpoint = Setpoint()
        self.priority = PRIORITY_DISABLE
        self.planner = Planner()
        # what the high-level commander knows of the state when its planner is not flying (rad for yaw)
        self.hl_pos = (0.0, 0.0, 0.0)
        self.hl_vel = (0.0, 0.0, 0.0)
        self.hl_yaw = 0.0
        self.last_state = StateEstimate()

    def set_setpoint(self, sp: Setpoint, priority: int, tick_ms: int) -> None:
        if priority >= self.priority:
            sp.timestamp_ms = tick_ms
            self.setpoint = sp
            self.priority = priority
            if priority > PRIORITY_HIGHLEVEL:
                # commander.c: "Stop the high-level planner so it will forget its current state"
                # (crtpCommanderHighLevelStop: idle, so a later take-off is accepted)
                self.planner.stop()

    def relax_priority(self) -> None:
        """``commanderRelaxPriority`` (the notify-setpoint-stop meta command)."""
        self._tell_state(self.last_state)
        self.priority = PRIORITY_LOWEST

    def _tell_state(self, state: StateEstimate) -> None:
        self.hl_pos = (state.x, state.y, state.z)
        self.hl_vel = (state.vx, state.vy, state.vz)
        self.hl_yaw = math.radians(state.yaw)

    def high_level_setpoint(self, state: StateEstimate, t: float) -> Setpoint | None:
        """``crtpCommanderHighLevelGetSetpoint`` for one 100 Hz tick."""
        goal = self.planner.current_goal(t)
        if self.planner.state in (IDLE, DISABLED):
            self._tell_state(state)
            return Setpoint() if self.planner.state == IDLE else None
        if goal is None:
            self.planner.disable()
            return None
        self.hl_pos, self.hl_vel, self.hl_yaw = goal.pos, goal.vel, goal.yaw
        return Setpoint(
            mode_x=MODE_ABS,
            mode_y=MODE_ABS,
            mode_z=MODE_ABS,
            mode_roll=MODE_DISABLE,
            mode_pitch=MODE_DISABLE,
            mode_yaw=MODE_ABS,
            x=goal.pos[0],
            y=goal.pos[1],
            z=goal.pos[2],
            vx=goal.vel[0],
            vy=goal.vel[1],
            vz=goal.vel[2],
            yaw=math.degrees(goal.yaw),
            yaw_rate=math.degrees(goal.yaw_rate),
        )

    # ---- high-level commands (return 0 on success, like the firmware's reply code)
    def takeoff(self, height: float, duration: float, yaw: float | None, t: float) -> int:
        hover_yaw = self.hl_yaw if yaw is None else yaw
        return self.planner.takeoff(self.hl_pos, self.hl_yaw, height, hover_yaw, duration, t)

    def land(self, height: float, duration: float, yaw: float | None, t: float) -> int:
        hover_yaw = self.hl_yaw if yaw is None else yaw
        return self.planner.land(self.hl_pos, self.hl_yaw, height, hover_yaw, duration, t)

    def go_to(self, pos, yaw: float, duration: float, relative: bool, t: float) -> int:
        current = self.planner.current_goal(t)
        if current is None:
            current = Goal(self.hl_pos, self.hl_vel, (0.0, 0.0, 0.0), self.hl_yaw, 0.0)
        return self.planner.go_to(current, pos, yaw, duration, relative, t)

    def stop(self) -> None:
        self.planner.stop()
