"""Real time: the unmodified cflib sets the patch's switch over the link and the SNN on deck_sim (wall
clock, bytes over its UART pty) flies the simulated Crazyflie; the stream reaches cflib's app channel."""

from __future__ import annotations

import time

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.mocap import TruthMocap
from crazyflie_sim.sim_time import RealtimeRunner
from neurocf_common.protocols.appstream import StreamReceiver


@pytest.fixture
def realtime_deck_cf(deck_sim_binary):
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver(SimFleet())
    sim = SimCrazyflie(SimConfig(teensy_deck=True), seed=3)
    deck = DeckInTheLoop.start(sim, mode="realtime", weights=default_weights())
    runner = RealtimeRunner(sim).start()
    fleet.attach(0, sim, runner=runner)
    yield sim
    fleet.close()
    runner.stop()
    deck.close()
    unregister_sim_driver()


def test_cflib_switches_the_snn_on_and_it_flies_in_real_time(realtime_deck_cf):
    sim = realtime_deck_cf
    seen: list[dict] = []
    receiver, samples = StreamReceiver(), []
    with SyncCrazyflie("sim://0", cf=Crazyflie()) as scf:
        cf = scf.cf
        scf.wait_for_params()
        assert cf.param.get_value("deck.bcTeensy") == "1"
        config = LogConfig("snn", 50)
        for name in ("snn_link.active", "snn_link.status", "snn_link.rtt", "stateEstimate.z"):
            config.add_variable(name)
        config.data_received_cb.add_callback(lambda ts, data, conf: seen.append(dict(data)))
        cf.log.add_config(config)
        config.start()
        cf.appchannel.packet_received.add_callback(lambda data: samples.extend(receiver.feed(bytes(data))))
        with TruthMocap(cf, sim):
            cf.param.set_value("snn_ctl.enable", 1)
            cf.param.set_value("snn_ctl.stream", 1)
            time.sleep(0.5)
            cf.high_level_commander.takeoff(0.6, 1.5)
            time.sleep(3.0)
            flying = sim.true_state().position[2]
            cf.param.set_value("snn_ctl.stream", 0)
            cf.high_level_commander.land(0.0, 1.5)
            time.sleep(1.0)
        config.stop()
    airborne = [row for row in seen if row["stateEstimate.z"] > 0.3]
    assert airborne, "never took off"
    snn_rows = [row for row in airborne if row["snn_link.active"] == 3]
    counters = {**sim.patch.link.counters(), "lost": sim.patch.port.lost_replies}
    # the deck answers in time on the wall clock too
    assert len(snn_rows) > 0.9 * len(airborne), (len(snn_rows), len(airborne), counters)
    assert all(row["snn_link.status"] == 1 for row in snn_rows)
    assert all(row["snn_link.rtt"] == 986 for row in snn_rows)  # the wire model at 460 800 baud
    assert 0.4 < flying < 0.8
    assert len(samples) > 500 and any(s.snn_axes == 3 for s in samples), (len(samples), receiver.lost_samples)
