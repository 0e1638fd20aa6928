"""The flight test waits for the supervisor over the real cflib stack: it arms a Crazyflie that does not
auto-arm, and refuses a locked one with the state in words (instead of a take-off dropped in silence)."""

from __future__ import annotations

import pytest

from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.sim_time import RealtimeRunner
from groundstation.crazyflie.link import connect
from groundstation.flight.readiness import describe_supervisor, wait_until_ready
from neurocf_common.errors import UserFacingError


@pytest.fixture
def manual_arm_fleet():
    def make(index: int):
        sim = SimCrazyflie(SimConfig(auto_arm=False), seed=index)
        return sim, RealtimeRunner(sim).start()

    unregister_sim_driver()
    fleet = register_sim_driver(SimFleet(make))
    yield fleet
    fleet.close()
    unregister_sim_driver()


def test_a_crazyflie_that_waits_for_arming_is_armed(manual_arm_fleet, tmp_path):
    link = connect("sim://0", timeout_s=30.0, cache_dir=tmp_path)
    try:
        sim = manual_arm_fleet.sim(0)
        assert not sim.supervisor.armed
        assert wait_until_ready(link.cf, link.cf.supervisor, timeout_s=10.0) is None
        assert sim.supervisor.armed and sim.supervisor.can_fly
    finally:
        link.close()


def test_a_locked_crazyflie_is_refused_in_words(manual_arm_fleet, tmp_path):
    link = connect("sim://1", timeout_s=30.0, cache_dir=tmp_path)
    try:
        link.cf.supervisor.send_emergency_stop()
        with pytest.raises(UserFacingError, match="locked: restart the Crazyflie"):
            wait_until_ready(link.cf, link.cf.supervisor, timeout_s=10.0)
    finally:
        link.close()


def test_describe_supervisor():
    assert describe_supervisor(0x000B) == "0x000b (can be armed, armed, can fly)"
    assert "pre-flight checks pending" in describe_supervisor(0)
