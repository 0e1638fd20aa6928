"""A simulated Crazyflie 2.1 that the real cflib talks to, with the SNN deck's real code in the loop.

Its parts, each a subpackage:

- ``physics``: the rigid body, motors, battery and IMU at 1 kHz;
- ``firmware``: the stabilizer loop of crazyflie-firmware 2026.08 (controllers, commander, planner,
  supervisor, estimator, mixer), its log variables and parameters, the µSD card, the patch's rate hook;
- ``crtp``: the CRTP responder for cflib, byte for byte (``sim://N`` in process, ``udp://`` over
  loopback), and faults on the simulated radio link;
- ``deck``: the simulated SNN deck in the loop (``deck_sim`` over ptys, or its code in process);
- ``patch_c``: the firmware patch's pure-C state machines, loaded with ctypes;
- ``sim_time``: real-time and lock-step stepping.

``register(SimOptions(...))`` (``registration.py``) makes ``sim://N`` reach a fleet of them. The package
uses ``training`` (the reference PID, the µSD log format) and ``neurocf_common``, never the ground
station (an import-linter contract in pyproject.toml).
"""

from crazyflie_sim.registration import SimOptions, SimRegistration, register

__all__ = ["SimOptions", "SimRegistration", "register"]
