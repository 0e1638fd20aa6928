"""Flying helpers for the sim-deck tests (lock step)."""

from __future__ import annotations

from crazyflie_sim.firmware.crazyflie import SimCrazyflie


def take_off_on_the_snn(cf: SimCrazyflie, settle_s: float = 2.5) -> None:
    cf.advance(0.5)
    cf.variables.find_param("snn_ctl.enable").set(1)
    assert cf.hl_takeoff(1.0, 2.0) == 0
    cf.advance(settle_s)


def to_period_boundary(cf: SimCrazyflie) -> None:
    """Step to just before a rate-loop tick (ticks 0, 2, 4, ... run the 500 Hz loop)."""
    while cf.tick % 2:
        cf.step()


def periods_until(cf: SimCrazyflie, condition, limit: int) -> int | None:
    for n in range(1, limit + 1):
        cf.advance(0.002)
        if condition():
            return n
    return None
