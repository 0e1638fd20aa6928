"""The simulated Crazyflie: physics, the firmware's control stack, the CRTP responder that the real cflib
talks to (``sim://`` in process, ``udp://`` over loopback), the simulated µSD card, and the bridge to the
simulated deck (``deck_sim``)."""
