"""What every part of the project shares, and nothing else: the user-facing error type, progress events,
cancel tokens, the repository's paths and the Python mirrors of the wire formats.

It sits below ``training``, ``crazyflie_sim`` and ``groundstation`` and imports none of them (an
import-linter contract in pyproject.toml says so), so any of them can use it without a cycle.
"""
