"""Ground station for the neuromorphic Crazyflie: link, telemetry, datasets, deck client, flight tests,
the simulated Crazyflie (``crazyflie_sim``) and the Textual TUI (``groundstation.tui``, the only
part that imports Textual)."""

__version__ = "0.1.0"
