"""The simulated SNN deck (``deck_sim``) in the simulated Crazyflie's loop: the UART bridge
(``bridge.py``) and the headless flights that exercise it (``flights.py``). See docs/simulator.md."""
