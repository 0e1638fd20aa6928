"""The deck (Teensy 4.0 running the SNN) as the ground station reaches it over USB."""
