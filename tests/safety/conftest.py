"""Hypothesis profiles for the safety tests: ``ci`` (loaded) is derandomised with fixed example counts,
so every run tries the same inputs; ``explore`` (``pytest --hypothesis-profile=explore``) searches wider
with fresh randomness."""

from __future__ import annotations

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=100,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", max_examples=5000, deadline=None)
settings.load_profile("ci")
