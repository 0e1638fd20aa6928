"""The SNN flies only inside the PID controller, and the patch's link-loss landing is only for flights
that need it (issue #17): an SNN flight under Mellinger is refused naming it; a flight that never had a
radio link is never landed by the failsafe, while one that ``fly`` arms is."""

from __future__ import annotations

import pytest

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.patch_c.failsafe import SafeState
from crazyflie_sim.patch_c.link_state import LinkStatus
from crazyflie_sim.sim_time import RealtimeRunner, SimClock
from groundstation.cli import main

SEQUENCE = """
name: short-hover
steps:
  - {takeoff: {height: 0.5, duration: 1.0}}
  - {hold: 1.0}
  - {land: {duration: 1.0}}
"""


@pytest.fixture
def patched_sim(simulator):
    """A patched simulated Crazyflie (no deck answering) at sim://9 of the registered fleet."""
    sim = SimCrazyflie(SimConfig(teensy_deck=True), seed=9)
    runner = RealtimeRunner(sim).start()
    simulator.fleet.attach(9, sim, runner)
    return sim


def test_an_snn_flight_under_mellinger_is_refused_naming_the_controller(patched_sim, tmp_path, capsys):
    sequence = tmp_path / "hover.yaml"
    sequence.write_text(SEQUENCE)
    patched_sim.set_controller_type(2)  # as `stabilizer.controller = 2` over cflib would
    code = main(["fly", str(sequence), "--uri", "sim://9", "--controller", "snn", "--timeout", "30"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "the controller in force is Mellinger (snn_link.ctrl = 2)" in err
    assert "stabilizer.controller = 1" in err
    assert patched_sim.patch.link.status == LinkStatus.NOT_PID and patched_sim.patch.active_mask == 0
    assert patched_sim.true_state().on_ground  # nothing took off


def _hover_without_radio(arm: int) -> tuple[SimCrazyflie, float | None]:
    """A flight started on the Crazyflie itself (the high-level commander called in process, as an onboard
    sequence would), no radio ever; returns the Crazyflie and when (simulated s) the failsafe landed it."""
    sim = SimCrazyflie(SimConfig(teensy_deck=True), seed=4)
    sim.patch.params.safe_arm = arm
    clock = SimClock(sim)
    # inside the firmware's first second, in which crtpIsConnected() reads up with no packet ever (its
    # lastPacketTick starts at 0): that artefact must not arm the landing (SNN_SAFE_LINK_EVIDENCE_US)
    clock.sleep(0.5)
    assert sim.hl_takeoff(1.0, 2.0) == 0
    landed_at = None
    for _ in range(80):  # 8 s of simulated time
        clock.sleep(0.1)
        if landed_at is None and sim.patch.safe.state in (SafeState.LANDING, SafeState.LANDED_AFTER_LOSS):
            landed_at = sim.time_s
    return sim, landed_at


def test_a_flight_without_radio_is_never_landed_by_the_failsafe():
    sim, landed_at = _hover_without_radio(arm=0)
    assert landed_at is None and sim.patch.safe.landings == 0
    assert sim.patch.safe.state == SafeState.UNARMED
    assert sim.true_state().position[2] == pytest.approx(1.0, abs=0.1)  # still hovering after 8 s


def test_the_same_flight_armed_explicitly_is_landed():
    sim, landed_at = _hover_without_radio(arm=1)
    # no radio packet within 1 s (crtpIsConnected) + snn_safe.landMs 500 ms after flying began
    assert landed_at is not None and landed_at < 5.0
    assert sim.true_state().on_ground and not any(sim.motor_commands)
