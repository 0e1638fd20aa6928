"""Fixtures for the sim-link tests: a fleet of stand-in Crazyflies behind the sim:// driver."""

from __future__ import annotations

import cflib.crtp
import pytest
from sim_link_stand_in import StandInCrazyflie

from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver


@pytest.fixture
def stand_in():
    return StandInCrazyflie()


@pytest.fixture
def sim_fleet():
    """A fleet whose sim://N are stand-ins (sim-fw's SimCrazyflie is not needed)."""
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver(SimFleet(factory=lambda index: (StandInCrazyflie(), None)))
    yield fleet
    fleet.close()
    unregister_sim_driver()
