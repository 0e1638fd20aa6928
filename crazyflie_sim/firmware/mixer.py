"""``power_distribution_quadrotor.c``: the legacy mixer and the cap (2026.08).

r = (int16)(roll / 2),  p = (int16)(pitch / 2)
m1 = T - r + p + yaw,  m2 = T - r - p - yaw,  m3 = T + r - p + yaw,  m4 = T + r + p - yaw
cap: if the largest exceeds 65535, subtract the excess from all four; then each >= idleThrust (>= 0)
"""

from __future__ import annotations

UINT16_MAX = 65535


def legacy_mix(thrust: float, roll: int, pitch: int, yaw: int) -> tuple[int, int, int, int]:
    """Uncapped motor requests (``motor.m1req``..``m4req``), as int32 like the firmware stores them."""
    r = int(roll / 2.0)
    p = int(pitch / 2.0)
    return (
        int(thrust - r + p + yaw),
        int(thrust - r - p - yaw),
        int(thrust + r - p + yaw),
        int(thrust + r + p - yaw),
    )


def cap(requests: tuple[int, int, int, int], idle_thrust: int = 0) -> tuple[int, int, int, int]:
    """``powerDistributionCap``: keep the differences, lose the top."""
    m1, m2, m3, m4 = requests
    highest = max(m1, m2, m3, m4)
    if highest > UINT16_MAX:
        reduction = highest - UINT16_MAX
        m1, m2, m3, m4 = m1 - reduction, m2 - reduction, m3 - reduction, m4 - reduction
    return (
        m1 if m1 > idle_thrust else idle_thrust,
        m2 if m2 > idle_thrust else idle_thrust,
        m3 if m3 > idle_thrust else idle_thrust,
        m4 if m4 > idle_thrust else idle_thrust,
    )
