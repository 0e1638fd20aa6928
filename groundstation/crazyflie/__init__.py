"""The ground station's side of a Crazyflie, over cflib: the link with its timeouts and events, parameter
helpers, and flashing its firmware. Plain cflib: which drivers exist (radio, USB, UDP, or a simulator
registered by the CLI) is cflib's business, decided before anything here runs."""
