"""The high-level commander's trajectory piece (crazyflie-firmware ``pptraj.c``,
``piecewise_plan_7th_order_no_jerk``), as pure functions: the simulator's planner flies it and the ground
station samples it to check a sequence's path against its geofence before anything takes off.

One piece per axis is a 7th-order polynomial over ``0 <= t <= T``::

    p(t) = sum_{k=0..7} c_k t^k

with position, velocity, acceleration and jerk fixed at both ends, jerk 0 at both ends:

    c0 = p0,  c1 = v0,  c2 = a0 / 2,  c3 = 0                       (p(0), p'(0), p''(0), p'''(0) = 0)
    [ T^4    T^5     T^6     T^7   ] [c4]   [ p1 - (c0 + c1 T + c2 T^2) ]
    [ 4T^3   5T^4    6T^5    7T^6  ] [c5] = [ v1 - (c1 + 2 c2 T)        ]   (p(T), p'(T), p''(T),
    [ 12T^2  20T^3   30T^4   42T^5 ] [c6]   [ a1 - 2 c2                 ]    p'''(T) = 0)
    [ 24T    60T^2   120T^3  210T^4] [c7]   [ 0                         ]

From rest to rest (v0 = a0 = v1 = a1 = 0) this is ``p0 + (p1 - p0) s(t / T)`` with the smoothstep
``s(u) = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7``, whose peak speed is ``35/16 |p1 - p0| / T`` at ``u = 1/2``.
After ``T`` the goal holds at the end point.
"""

from __future__ import annotations

import numpy as np


def poly7_nojerk(
    duration: float, p0: float, v0: float, a0: float, p1: float, v1: float, a1: float
) -> list[float]:
    """The eight coefficients (ascending powers) of the piece described in the module docstring."""
    t = duration
    c0, c1, c2 = p0, v0, a0 / 2.0
    rows = np.array(
        [
            [t**4, t**5, t**6, t**7],
            [4 * t**3, 5 * t**4, 6 * t**5, 7 * t**6],
            [12 * t**2, 20 * t**3, 30 * t**4, 42 * t**5],
            [24 * t, 60 * t**2, 120 * t**3, 210 * t**4],
        ]
    )
    rhs = np.array(
        [
            p1 - (c0 + c1 * t + c2 * t * t),
            v1 - (c1 + 2 * c2 * t),
            a1 - 2 * c2,
            0.0,
        ]
    )
    c4, c5, c6, c7 = np.linalg.solve(rows, rhs).tolist()
    return [c0, c1, c2, 0.0, c4, c5, c6, c7]


def poly_eval(c: list[float], t: float) -> tuple[float, float, float]:
    """Value, first and second derivative of sum c_k t^k."""
    p = v = a = 0.0
    power = 1.0  # t^k
    lower = 0.0  # t^(k-1)
    lowest = 0.0  # t^(k-2)
    for k in range(8):
        p += c[k] * power
        v += k * c[k] * lower
        a += k * (k - 1) * c[k] * lowest
        lowest, lower, power = lower, power, power * t
    return p, v, a
