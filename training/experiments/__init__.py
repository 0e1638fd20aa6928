"""The paper's analyses, reproducible: integral pathways on a double integrator, the derivative sweep,
windup, and a derivative that holds across the band (``docs/experiments.md``)."""
