"""sim-fw's SimCrazyflie flown by the unmodified cflib through sim://, in real time."""

from __future__ import annotations

import time

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.positioning.motion_commander import MotionCommander
from sim_link_stand_in import wait_for

from crazyflie_sim import sim_time as runner_module
from crazyflie_sim.crtp.sim_driver import SimFleet, register_sim_driver, unregister_sim_driver
from crazyflie_sim.firmware import crazyflie as crazyflie_module
from crazyflie_sim.mocap import TruthMocap


@pytest.fixture
def real_fleet():
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver(SimFleet())
    sim = crazyflie_module.SimCrazyflie(seed=4)
    runner = runner_module.RealtimeRunner(sim).start()
    fleet.attach(0, sim, runner=runner)
    yield fleet, sim, runner
    fleet.close()
    unregister_sim_driver()


def estimate_logger(cf: Crazyflie) -> dict:
    latest: dict = {}
    config = LogConfig("estimate", 10)
    for name in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z"):
        config.add_variable(name)
    config.data_received_cb.add_callback(lambda ts, data, conf: latest.update(data, ts=ts))
    cf.log.add_config(config)
    config.start()
    return latest


def distance(state, target) -> float:
    return sum((a - b) ** 2 for a, b in zip(state.position, target, strict=True)) ** 0.5


def test_high_level_commander_flight_in_real_time(real_fleet):
    fleet, sim, runner = real_fleet
    started = time.monotonic()
    with SyncCrazyflie("sim://0", cf=Crazyflie()) as scf:
        connect_s = time.monotonic() - started
        scf.wait_for_params()
        cf = scf.cf
        print(
            f"SimCrazyflie over sim://: connect {connect_s * 1000:.0f} ms, "
            f"{len(cf.log.toc.toc)} log groups, params after {time.monotonic() - started:.2f} s"
        )
        assert connect_s < 1.0
        estimate = estimate_logger(cf)
        with TruthMocap(cf, sim):
            cf.supervisor.send_arming_request(True)
            assert wait_for(lambda: cf.supervisor.is_armed and cf.supervisor.can_fly, 1.0)
            hl = cf.high_level_commander
            errors = {}
            wall0, sim0 = time.monotonic(), sim.time_s
            # 0.5 m: sim-fw's take-off overshoots by ~8 % of the height and decays slowly (its z
            # integrators wind up on the floor), which at 1 m stays above 5 cm for seconds.
            hl.takeoff(0.5, 2.0)
            time.sleep(3.0)
            overshoot = sim.true_state().position[2] - 0.5
            time.sleep(1.5)
            errors["hover (0, 0, 0.5)"] = distance(sim.true_state(), (0.0, 0.0, 0.5))
            hl.go_to(0.5, 0.0, 0.5, 0.0, 2.0)
            time.sleep(3.0)
            errors["go-to (0.5, 0, 0.5)"] = distance(sim.true_state(), (0.5, 0.0, 0.5))
            estimate_error = abs(estimate["stateEstimate.x"] - 0.5) + abs(estimate["stateEstimate.z"] - 0.5)
            hl.land(0.0, 2.0)
            time.sleep(3.0)
            landed = sim.true_state()
            errors["land (0.5, 0, 0)"] = distance(landed, (0.5, 0.0, 0.0))
            wall_s, sim_s = time.monotonic() - wall0, sim.time_s - sim0
    print(
        f"take-off overshoot 1 s after the trajectory ended {overshoot * 100:.1f} cm; target errors: "
        + ", ".join(f"{k} {v * 100:.1f} cm" for k, v in errors.items())
        + f"; {sim_s:.2f} s simulated in {wall_s:.2f} s wall, max lag {runner.max_lag_s * 1000:.1f} ms"
    )
    assert all(error < 0.05 for error in errors.values()), errors
    assert estimate_error < 0.1  # the logged estimate agrees with the truth
    assert landed.on_ground
    assert abs(sim_s - wall_s) < 0.1  # real time


def test_motion_commander_velocity_setpoints(real_fleet):
    fleet, sim, runner = real_fleet
    with SyncCrazyflie("sim://0", cf=Crazyflie()) as scf:
        scf.wait_for_params()
        with TruthMocap(scf.cf, sim):
            scf.cf.supervisor.send_arming_request(True)
            assert wait_for(lambda: scf.cf.supervisor.is_armed and scf.cf.supervisor.can_fly, 1.0)
            with MotionCommander(scf, default_height=0.4) as mc:
                time.sleep(0.5)
                hover = sim.true_state().position
                mc.forward(0.3, velocity=0.3)
                moved = sim.true_state().position
    print(f"MotionCommander: hover at {hover}, after forward(0.3) at {moved}")
    assert abs(hover[2] - 0.4) < 0.08
    assert 0.2 < moved[0] - hover[0] < 0.4


def test_default_fleet_starts_a_simulated_crazyflie_per_uri():
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()
    fleet = register_sim_driver()
    console = []
    cf = Crazyflie()
    cf.console.receivedChar.add_callback(console.append)
    try:
        with SyncCrazyflie("sim://2", cf=cf) as scf:
            scf.wait_for_params()
            assert wait_for(lambda: "\n" in "".join(console), 1.0)  # the boot banner
            sim = fleet.sim(2)
            assert isinstance(sim, crazyflie_module.SimCrazyflie) and sim.seed == 2
            before = sim.time_s
            time.sleep(0.3)
            assert 0.2 < sim.time_s - before < 0.4  # its realtime runner is stepping it
        assert "sim://2" in [uri for uri, _ in cflib.crtp.scan_interfaces()]
    finally:
        fleet.close()
        unregister_sim_driver()
