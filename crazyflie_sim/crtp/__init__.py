"""The CRTP link of the simulated Crazyflie, byte for byte as crazyflie-firmware 2026.08 answers cflib.

- ``responder``: ``CrtpResponder(sim)``, packets in and out by port (``log_service``, ``param_service``,
  ``platform_service``, ``commander_service``), on the simulator's clock.
- ``link``: ``SimLink``, one client to one simulated Crazyflie, through ``crazyflie_sim.crtp.link_faults``.
- ``sim_driver``: ``register_sim_driver(fleet)`` and ``SimFleet`` for ``sim://N`` in cflib.
- ``udp_server``: ``UdpCrtpServer`` for ``udp://127.0.0.1:19850`` (``groundstation sim serve``).

The wire formats are documented in docs/simulator-link.md. Nothing is imported here, so that importing
one module does not pull in cflib or the others.
"""
