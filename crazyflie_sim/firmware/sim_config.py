"""Configuration of one simulated Crazyflie (everything that is not a firmware parameter)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from crazyflie_sim.physics import PROPELLERS, PhysicsParams, Turbulence
from neurocf_common.errors import UserFacingError

CF_MASS_KG = 0.029  # platform_defaults_cf2.h
CF_MASS_UPGRADE_KG = 0.0325  # with the thrust upgrade kit
TEENSY_DECK_MASS_KG = 0.006  # the paper's Crazyflie with its Teensy 4.0 deck weighed 35 g


@dataclass(frozen=True)
class SimConfig:
    """``propellers``: "legacy" (what the 2023 flights most likely had, the default here), "plus" (the
    firmware's default, 2.1+ propellers) or "upgrade" (thrust upgrade kit, 32.5 g airframe).
    ``teensy_deck``: the SNN deck is mounted (adds ``deck_mass_kg``). ``usd_dir``: a directory that plays
    the µSD card (holds ``config.txt`` and receives ``logNN``); None: no µSD deck. ``auto_arm``: the cf2
    default; False behaves like ``CONFIG_MOTORS_REQUIRE_ARMING`` (cflib must send the arming request)."""

    propellers: str = "legacy"
    teensy_deck: bool = False
    deck_mass_kg: float = TEENSY_DECK_MASS_KG
    extra_mass_kg: float = 0.0
    auto_arm: bool = True
    usd_dir: Path | None = None
    physics_overrides: dict = field(default_factory=dict)  # any PhysicsParams field
    position_noise_m: float = 0.0005
    velocity_noise_mps: float = 0.005
    attitude_noise_deg: float = 0.005
    velocity_lag_s: float = 0.08
    # calibrated on the real flights: hold RMS of the position test; gyro and D-term spectra of pid_flown
    turbulence: Turbulence = Turbulence((0.0015, 0.0015, 0.0005), 1.0, (3e-5, 3e-5, 1e-5), 0.05)

    def physics(self) -> PhysicsParams:
        if self.propellers not in PROPELLERS:
            raise UserFacingError(
                f"SimConfig.propellers must be one of {sorted(PROPELLERS)}, not {self.propellers!r}"
            )
        mass = CF_MASS_UPGRADE_KG if self.propellers == "upgrade" else CF_MASS_KG
        if self.teensy_deck:
            mass += self.deck_mass_kg
        mass += self.extra_mass_kg
        values = {"mass": mass, "propellers": PROPELLERS[self.propellers]}
        unknown = set(self.physics_overrides) - set(PhysicsParams.__dataclass_fields__)
        if unknown:
            raise UserFacingError(f"SimConfig.physics_overrides: unknown fields {sorted(unknown)}")
        values.update(self.physics_overrides)
        return PhysicsParams(**values)
