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


def test_the_sim_deck_switch_makes_sim_uris_carry_the_deck(deck_sim_binary):
    from crazyflie_sim.registration import register, unregister
    from groundstation.cli import build_parser
    from groundstation.cli.sim_registration import register_simulator

    unregister()
    with_deck = register_simulator(build_parser().parse_args(["--sim-deck", "doctor"]))
    try:
        assert with_deck.fleet.sim(0).patch is not None  # the firmware patch is flashed, deck_sim attached
        assert register_simulator(build_parser().parse_args(["--sim-deck", "doctor"])) is with_deck
        stock = register_simulator(build_parser().parse_args(["doctor"]))  # other options: a new fleet
        assert stock is not with_deck and stock.fleet.sim(0).patch is None  # the stock firmware
        assert register() is stock
    finally:
        unregister()
