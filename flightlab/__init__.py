"""The virtual flight lab: the ground station's flight runner flying the simulated Crazyflie headless, in
lock step, with the SNN deck in the loop.

This is the one package allowed to import both the ground station's core (the runner, sequences,
metrics) and the simulator; neither of them imports it (import-linter contracts in pyproject.toml). A
headless flight is the same ``FlightRunner`` that ``groundstation fly`` uses over cflib, flying the same
YAML sequences, with the simulator as its clock, commander and telemetry (``headless.py``).
"""
