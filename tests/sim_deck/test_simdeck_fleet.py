"""The README's run command serves sim:// Crazyflies that carry the patch and a real-time deck_sim: the
unmodified cflib connects, finds the patch's variables, and sees the deck's link come up."""

from __future__ import annotations

import time

import cflib.crtp
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from crazyflie_sim.deck.fleet import deck_factory
from crazyflie_sim.patch_c.link_state import LinkStatus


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


def test_the_sim_deck_switch_makes_sim_uris_carry_the_deck(deck_sim_binary, monkeypatch):
    from crazyflie_sim.crtp.sim_driver import SimDriver
    from groundstation.crazyflie.link import SIM_DECK_ENV, ensure_drivers

    unregister_sim_driver()
    monkeypatch.setenv(SIM_DECK_ENV, "1")
    ensure_drivers("sim://0")
    driver = next(cls for cls in cflib.crtp.CLASSES if isinstance(cls, type) and issubclass(cls, SimDriver))
    try:
        assert driver.fleet.sim(0).patch is not None  # the firmware patch is flashed, deck_sim attached
    finally:
        driver.fleet.close()
        unregister_sim_driver()
    monkeypatch.delenv(SIM_DECK_ENV)
    ensure_drivers("sim://0")
    driver = next(cls for cls in cflib.crtp.CLASSES if isinstance(cls, type) and issubclass(cls, SimDriver))
    try:
        assert driver.fleet.sim(0).patch is None  # without the switch: the stock firmware
    finally:
        driver.fleet.close()
        unregister_sim_driver()
