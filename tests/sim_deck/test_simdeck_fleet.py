"""The README's run command serves sim:// Crazyflies that carry the patch and a real-time deck_sim: the
unmodified cflib connects, finds the patch's variables, and sees the deck's link come up."""

from __future__ import annotations

import time

import cflib.crtp
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from groundstation.sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from groundstation.sim.snn_deck.fleet import deck_factory
from groundstation.sim.snn_link import LinkStatus


def test_deck_fleet_serves_a_patched_crazyflie_whose_deck_answers(deck_sim_binary):
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver(SimFleet(deck_factory()))
    try:
        scf = SyncCrazyflie("sim://0")
        scf.open_link()
        try:
            scf.wait_for_params()
            assert scf.cf.param.get_value("snn_ctl.enable") == "0"  # the SNN starts switched off
            sim = fleet.sim(0)
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:
                if sim.variables.find_log("snn_link.status").get() == LinkStatus.OK:
                    break
                time.sleep(0.05)
            assert sim.variables.find_log("snn_link.status").get() == LinkStatus.OK
        finally:
            scf.close_link()
    finally:
        fleet.close()
        unregister_sim_driver()
