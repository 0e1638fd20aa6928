"""The high-level commander's planner (``planner.c``, ``pptraj.c``): one 7th-order polynomial piece per
axis (x, y, z, yaw) from the current goal to the target, with position, velocity, acceleration and jerk
given at both ends (``piecewise_plan_7th_order_no_jerk``: jerk 0 at both ends)::

    p(t) = sum_{k=0..7} c_k t^k,  0 <= t <= T
    c0 = p0, c1 = v0, c2 = a0 / 2, c3 = 0 (j0 = 0)
    c4..c7 solve p(T) = p1, p'(T) = v1, p''(T) = a1, p'''(T) = 0

After T the goal holds at the end point. Take-off and landing start from the current state at rest;
go-to starts from the current goal (position, velocity, acceleration), so a go-to during a go-to is smooth.
States: IDLE (stopped; the commander then sends the null setpoint), FLYING, LANDING (becomes IDLE when
the piece ends), DISABLED (the goal could not be evaluated; a low-level setpoint stops the planner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from neurocf_common.hl_plan import poly7_nojerk, poly_eval

IDLE = 0
FLYING = 1
LANDING = 2
DISABLED = 3


@dataclass(frozen=True)
class Goal:
    """``traj_eval``: position m, velocity m/s, acceleration m/s^2, yaw rad and yaw rate rad/s (world)."""

    pos: tuple[float, float, float]
    vel: tuple[float, float, float]
    acc: tuple[float, float, float]
    yaw: float
    yaw_rate: float


@dataclass(frozen=True)
class Piece:
    t_begin: float
    duration: float
    coeffs: tuple[list[float], list[float], list[float], list[float]]  # x, y, z, yaw

    def eval(self, t: float) -> Goal:
        tau = min(max(t - self.t_begin, 0.0), self.duration)
        ex, ey, ez, eyaw = (poly_eval(c, tau) for c in self.coeffs)
        return Goal((ex[0], ey[0], ez[0]), (ex[1], ey[1], ez[1]), (ex[2], ey[2], ez[2]), eyaw[0], eyaw[1])

    def finished(self, t: float) -> bool:
        return t - self.t_begin >= self.duration


def normalize_radians(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def shortest_signed_angle(start: float, goal: float) -> float:
    return normalize_radians(goal - start)


def plan_piece(
    t_begin: float,
    duration: float,
    start: Goal,
    target_pos: tuple[float, float, float],
    target_yaw: float,
) -> Piece:
    curr_yaw = normalize_radians(start.yaw)
    goal_yaw = curr_yaw + shortest_signed_angle(curr_yaw, normalize_radians(target_yaw))
    duration = max(duration, 1e-3)
    coeffs = tuple(
        poly7_nojerk(duration, start.pos[k], start.vel[k], start.acc[k], target_pos[k], 0.0, 0.0)
        for k in range(3)
    ) + (poly7_nojerk(duration, curr_yaw, start.yaw_rate, 0.0, goal_yaw, 0.0, 0.0),)
    return Piece(t_begin, duration, coeffs)  # type: ignore[arg-type]


class Planner:
    def __init__(self) -> None:
        self.state = IDLE
        self.piece: Piece | None = None

    def current_goal(self, t: float) -> Goal | None:
        if self.state == LANDING and self.piece is not None and self.piece.finished(t):
            self.state = IDLE
            return self.piece.eval(t)
        if self.state in (FLYING, LANDING) and self.piece is not None:
            return self.piece.eval(t)
        return None

    def takeoff(self, pos, yaw: float, height: float, hover_yaw: float, duration: float, t: float) -> int:
        """``plan_takeoff``: refused (1) unless idle."""
        if self.state != IDLE:
            return 1
        start = Goal(tuple(pos), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0)
        self.piece = plan_piece(t, duration, start, (pos[0], pos[1], height), hover_yaw)
        self.state = FLYING
        return 0

    def land(self, pos, yaw: float, height: float, hover_yaw: float, duration: float, t: float) -> int:
        if self.state == LANDING:
            return 1
        start = Goal(tuple(pos), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0)
        self.piece = plan_piece(t, duration, start, (pos[0], pos[1], height), hover_yaw)
        self.state = LANDING
        return 0

    def go_to(
        self, current: Goal, target_pos, target_yaw: float, duration: float, relative: bool, t: float
    ) -> int:
        if relative:
            target_pos = tuple(current.pos[k] + target_pos[k] for k in range(3))
            target_yaw += current.yaw
        self.piece = plan_piece(t, duration, current, tuple(target_pos), target_yaw)
        self.state = FLYING
        return 0

    def stop(self) -> None:
        self.state = IDLE

    def disable(self) -> None:
        self.state = DISABLED

    def is_finished(self, t: float) -> bool:
        return self.piece is None or self.piece.finished(t)
