"""The simulated Crazyflie's firmware: the stabilizer loop of crazyflie-firmware 2026.08 (PID controller,
commander and high-level commander, supervisor, estimator, power distribution), its log variables and
parameters, and the µSD-card deck. ``crazyflie.SimCrazyflie`` ties it to the physics."""
