"""``GroundStationApp.session_ended``, what the web driver calls when the tab's session goes away (the
browser tests drive it end to end): in mid-flight, with the help screen open on top of the panes and the
call repeated (the tab's "quit" and the server's shutdown both ask), it lands the simulated Crazyflie
gently and then exits; a repeat never escalates to stopping the motors in the air, as a second ctrl+q
does."""

from __future__ import annotations

import asyncio

from crazyflie_sim.crtp.sim_driver import parse_sim_uri
from crazyflie_sim.registration import register
from groundstation.tui.app import GroundStationApp
from groundstation.tui.help_screen import HelpScreen

GENTLE_DESCENT_MPS = 1.0
NEAR_GROUND_M = 0.2


async def _until(pilot, predicate, limit_s: float) -> bool:
    """Let the app run until ``predicate()`` holds (``limit_s`` is a hang guard)."""
    for _ in range(int(limit_s / 0.05)):
        if predicate():
            return True
        await pilot.pause(0.05)
    return bool(predicate())


def test_session_ended_in_mid_flight_lands_once_even_when_repeated(tmp_path):
    uri = "sim://6"  # a Crazyflie of its own, fresh on the ground
    simulator = register()  # as `groundstation tui` registers it
    sim = simulator.fleet.sim(parse_sim_uri(uri))
    app = GroundStationApp(
        uri=uri,
        history_path=tmp_path / "history.json",
        data_root=tmp_path / "data",
        autoconnect=True,
        simulator=simulator,
    )
    descent: list[tuple[float, float, bool]] = []  # (z, vz, motors on) from the moment the session ended

    async def run() -> None:
        async with app.run_test(size=(120, 40)) as pilot:
            assert await _until(pilot, lambda: app.status.battery_v is not None, 30)
            app.action_show_tab("flight")
            app.query_one("#area-clear").value = True
            await pilot.pause(0.6)  # the checklist refreshes twice a second
            app.action_fly()  # hover: 14 s if left alone
            assert await _until(pilot, lambda: sim.true_state().position[2] > 0.3, 30)
            app.push_screen(HelpScreen())
            await pilot.pause(0.1)
            started_s = sim.time_s
            app.call_later(app.session_ended)  # as the driver does, from the tab's "quit"
            app.call_later(app.session_ended)  # and again, from the server's shutdown
            while app.is_running and sim.time_s - started_s < 30:
                state = sim.true_state()
                motors = any(sim.motor_ratio(k) for k in range(4))
                descent.append((state.position[2], state.velocity[2], motors))
                await asyncio.sleep(0.02)
            assert not app.is_running, "the app did not exit after landing"

    asyncio.run(run())
    state = sim.true_state()
    assert state.on_ground and [sim.motor_ratio(k) for k in range(4)] == [0, 0, 0, 0]
    assert min(vz for z, vz, _ in descent if z > NEAR_GROUND_M) > -GENTLE_DESCENT_MPS
    cut = next(z for z, _, motors in descent if not motors)
    assert cut < NEAR_GROUND_M, f"the motors stopped at {cut:.2f} m"
