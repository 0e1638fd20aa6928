"""The firmware patch's link-loss failsafe in the simulated Crazyflie (headless, lock-step).

A radio is simulated by reporting a packet from the ground every 10 ms (as cflib's polling does), until
the link "drops". Rule and defaults: cf_firmware_patch/src/snn_failsafe.h.
"""

from __future__ import annotations

import re

import pytest

from crazyflie_sim.firmware import supervisor as sv
from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.sim_config import SimConfig
from crazyflie_sim.patch_c.failsafe import DEFAULT_LAND_MS, RADIO_ACTIVITY_TIMEOUT_S, SafeState

HEIGHT = 0.5
HOVER_TOLERANCE_M = 0.08  # the simulated PID hovers 0.51-0.56 m for a 0.5 m goal
LANDING_S = max((HEIGHT + HOVER_TOLERANCE_M) / 0.4, 1.0)  # the longest of the rule's max(z / 0.4 m/s, 1 s)


class RadioFlight:
    """Steps the simulator with the radio on or off and records (t, z, any motor on, failsafe state)."""

    def __init__(self, cf: SimCrazyflie) -> None:
        self.cf = cf
        self.radio = True
        self.rows: list[tuple[float, float, bool, int]] = []

    def run(self, seconds: float) -> None:
        cf = self.cf
        for _ in range(int(round(seconds * 1000))):
            if self.radio and cf.tick % 10 == 0:
                cf.radio_packet_received()
            cf.step()
            state = int(cf.patch.safe.state) if cf.patch is not None else -1
            self.rows.append((cf.time_s, cf.true_state().position[2], any(cf.motor_commands), state))

    def first(self, predicate, after: float = 0.0) -> float | None:
        return next((t for t, z, on, s in self.rows if t >= after and predicate(z, on, s)), None)


def hover(config: SimConfig, seed: int = 0) -> RadioFlight:
    cf = SimCrazyflie(config, seed=seed)
    flight = RadioFlight(cf)
    flight.run(0.5)  # boot: auto-arm, flight allowed
    assert cf.hl_takeoff(HEIGHT, 1.0) == 0
    flight.run(1.5)
    assert cf.hl_go_to(0.2, 0.0, HEIGHT, 0.0, 1.0) == 0
    flight.run(1.5)
    assert cf.supervisor.is_flying
    return flight


def test_link_lost_under_the_high_level_commander_lands_and_stops_the_motors():
    flight = hover(SimConfig(teensy_deck=True))
    cf = flight.cf
    assert cf.patch.safe.state == SafeState.WATCHING
    t_drop = cf.time_s
    flight.radio = False
    flight.run(8.0)

    due = t_drop + RADIO_ACTIVITY_TIMEOUT_S + DEFAULT_LAND_MS / 1000.0
    t_landing = flight.first(lambda z, on, s: s == SafeState.LANDING)
    assert t_landing is not None and due - 0.011 <= t_landing <= due + 0.021, (t_landing, due)
    assert flight.first(lambda z, on, s: z < HEIGHT - 0.1, after=t_drop) > t_landing  # hovered until then
    t_off = flight.first(lambda z, on, s: not on, after=t_drop)
    assert t_off is not None and t_off <= t_landing + LANDING_S + 0.2, (t_off, t_landing)
    assert all(z < 0.05 for t, z, on, s in flight.rows if t >= t_off + 0.5)
    assert not any(on for t, z, on, s in flight.rows if t >= t_off)
    assert cf.true_state().on_ground
    # the supervisor calls it landed 2 s after the motors stopped (its is-flying hysteresis)
    assert cf.patch.safe.state == SafeState.LANDED_AFTER_LOSS
    assert cf.variables.find_log("snn_safe.state").get() == SafeState.LANDED_AFTER_LOSS
    lines = [line for line in cf.console_lines() if "failsafe landing" in line]
    assert len(lines) == 1, lines
    found = re.search(r"from (\d+) cm over (\d+) ms \(landMs 500, error 0\)", lines[0])
    assert found is not None, lines
    assert int(found.group(2)) == pytest.approx(int(found.group(1)) / 0.4 * 10, abs=25)  # z / 0.4 m/s
    assert cf.patch.safe.landings == 1


def test_returning_link_does_not_cancel_the_landing():
    flight = hover(SimConfig(teensy_deck=True))
    cf = flight.cf
    flight.radio = False
    flight.run(RADIO_ACTIVITY_TIMEOUT_S + DEFAULT_LAND_MS / 1000.0 + 0.1)
    assert cf.patch.safe.state == SafeState.LANDING
    flight.radio = True
    flight.run(0.1)
    assert cf.patch.safe.state == SafeState.WATCHING
    flight.run(LANDING_S + 0.3)
    assert not any(cf.motor_commands) and cf.true_state().position[2] < 0.05


def test_disabled_or_stock_firmware_keeps_hovering():
    patched = SimCrazyflie(SimConfig(teensy_deck=True), seed=1)
    patched.variables.find_param("snn_safe.landMs").set(0)
    for cf in (patched, SimCrazyflie(SimConfig(), seed=1)):  # landMs 0; no patch: the stock firmware
        flight = RadioFlight(cf)
        flight.run(0.5)
        assert cf.hl_takeoff(HEIGHT, 1.0) == 0
        flight.run(2.0)
        flight.radio = False
        flight.run(5.0)
        assert abs(cf.true_state().position[2] - HEIGHT) < HOVER_TOLERANCE_M and all(cf.motor_commands)


def test_without_radio_the_link_reads_up_only_in_the_first_second_and_the_flight_is_not_armed():
    # crtpIsConnected() as radiolink.c computes it: lastPacketTick starts at 0 at boot
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=2)
    cf.advance(0.5)
    assert cf.radio_connected()
    assert cf.hl_takeoff(HEIGHT, 1.0) == 0
    cf.advance(5.0)
    assert not cf.radio_connected() and cf.patch.safe.state == SafeState.UNARMED
    assert abs(cf.true_state().position[2] - HEIGHT) < HOVER_TOLERANCE_M  # hovering on, not landed


@pytest.mark.parametrize("land_ms", [200, 1500])
def test_land_ms_parameter_sets_the_delay(land_ms):
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=4)
    cf.variables.find_param("snn_safe.landMs").set(land_ms)
    flight = RadioFlight(cf)
    flight.run(0.5)
    assert cf.hl_takeoff(HEIGHT, 1.0) == 0
    flight.run(2.0)
    t_drop = cf.time_s
    flight.radio = False
    flight.run(RADIO_ACTIVITY_TIMEOUT_S + land_ms / 1000.0 + 0.1)
    t_landing = flight.first(lambda z, on, s: s == SafeState.LANDING)
    assert t_landing is not None
    assert abs(t_landing - (t_drop + RADIO_ACTIVITY_TIMEOUT_S + land_ms / 1000.0)) <= 0.021


def test_low_level_setpoint_flight_is_landed_before_the_watchdog_cuts_the_motors():
    """cflib hover setpoints: the watchdog levels out at 0.5 s; the failsafe lands at 1.5 s, before the
    2 s motor cut."""
    cf = SimCrazyflie(SimConfig(teensy_deck=True), seed=5)
    flight = RadioFlight(cf)
    flight.run(0.5)
    for _ in range(300):  # 3 s of 100 Hz hover setpoints, climbing to HEIGHT
        cf.setpoint_hover(0.0, 0.0, 0.0, HEIGHT)
        flight.run(0.01)
    flight.radio = False
    t_drop = cf.time_s
    flight.run(6.0)
    t_off = flight.first(lambda z, on, s: not on, after=t_drop)
    assert t_off is not None and t_off > t_drop + 2.1  # past the watchdog's motor cut at 2 s: a landing
    assert cf.true_state().on_ground and cf.patch.safe.state == SafeState.LANDED_AFTER_LOSS
    z_at_cut = next(z for t, z, on, s in flight.rows if t >= t_off)
    assert z_at_cut < 0.05
    visited = {new for _, _, new in cf.supervisor.transitions}
    assert sv.WARNING_LEVEL_OUT in visited and not visited & {sv.EXCEPT_FREE_FALL, sv.LOCKED}
