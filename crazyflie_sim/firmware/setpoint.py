"""The firmware's ``setpoint_t`` and ``state_t`` (the parts the PID controller reads)."""

from __future__ import annotations

from dataclasses import dataclass

MODE_DISABLE = 0
MODE_ABS = 1
MODE_VELOCITY = 2


@dataclass(slots=True)
class Setpoint:
    """Per-axis modes (``stab_mode_t``) and values. All zero = the null setpoint: motors off."""

    timestamp_ms: int = 0
    mode_x: int = MODE_DISABLE
    mode_y: int = MODE_DISABLE
    mode_z: int = MODE_DISABLE
    mode_roll: int = MODE_DISABLE
    mode_pitch: int = MODE_DISABLE
    mode_yaw: int = MODE_DISABLE
    mode_quat: int = MODE_DISABLE
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    velocity_body: bool = False
    roll: float = 0.0  # deg (legacy: pitch positive nose up)
    pitch: float = 0.0
    yaw: float = 0.0
    roll_rate: float = 0.0  # deg/s
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0
    thrust: float = 0.0  # 0..65535

    def modes(self) -> tuple[int, ...]:
        return (
            self.mode_x, self.mode_y, self.mode_z, self.mode_roll, self.mode_pitch, self.mode_yaw,
            self.mode_quat, self.velocity_body,
        )  # fmt: skip


@dataclass(slots=True)
class StateEstimate:
    """``state_t``: position m, velocity m/s (world), attitude deg in the legacy convention (pitch positive
    nose up, the sign the PID controller expects), acceleration in g (world, gravity removed)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    az: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0
