"""The rate-stage seam: another controller can fly an axis while the stock PID keeps running."""

from __future__ import annotations

import struct

from simfw_helpers import Flight, take_off

from crazyflie_sim.firmware.crazyflie import SimCrazyflie
from crazyflie_sim.firmware.rate_stage import (
    SOURCE_PID,
    SOURCE_SNN,
    RateInput,
    RateOutput,
    StockPidRateStage,
)
from crazyflie_sim.firmware.uart import SimUart


def test_uart_delivers_bytes_after_wire_time_and_latency():
    uart = SimUart(baud=100_000, latency_s=0.001)  # 0.1 ms per byte
    uart.write(b"abc", 1.0)
    assert uart.read(1.0011) == b"a"  # first byte: 0.1 ms + 1 ms
    assert uart.read(1.0012) == b"b"
    assert uart.read(2.0) == b"c" and uart.pending() == 0


class EchoDeckStage:
    """A stand-in deck on a UART: it answers the stock PID's roll command one packet later; the stage flies
    the last fresh reply on roll and falls back to the PID when none has arrived."""

    def __init__(self, stock: StockPidRateStage) -> None:
        self.stock = stock
        self.to_deck = SimUart(1_000_000, 0.0002)
        self.from_deck = SimUart(1_000_000, 0.0002)
        self.last_reply: int | None = None
        self.flown: list[str] = []

    def step(self, inp: RateInput) -> RateOutput:
        pid = self.stock.step(inp)  # keeps running: logged terms, bumpless fallback
        self.to_deck.write(struct.pack("<h", pid.torque[0]), inp.time_s)
        request = self.to_deck.read(inp.time_s + 0.0019)  # the "deck" sees it within the 2 ms tick
        if len(request) == 2:
            self.from_deck.write(request, inp.time_s + 0.0019)
        reply = self.from_deck.read(inp.time_s)
        fresh = len(reply) >= 2
        if fresh:
            self.last_reply = struct.unpack("<h", reply[-2:])[0]
        roll = self.last_reply if fresh else pid.torque[0]
        source = SOURCE_SNN if fresh else SOURCE_PID
        self.flown.append(source)
        return pid._replace(
            torque=(roll, pid.torque[1], pid.torque[2]), flown_by=(source, SOURCE_PID, SOURCE_PID)
        )

    def reset(self) -> None:
        self.stock.reset()


def test_a_plugged_in_stage_flies_roll_while_the_stock_pid_runs_alongside():
    cf = SimCrazyflie(seed=9)
    stage = EchoDeckStage(cf.stock_rate_stage)  # the sim's own stock PID, whose terms are logged
    cf.set_rate_stage(stage)
    flight = Flight(cf)
    take_off(flight, 0.8, 2.0, 2.0)
    assert stage.flown.count(SOURCE_SNN) > 0.9 * len(stage.flown) - 300  # all but the first ticks and resets
    assert cf.controller.last_rate.flown_by[0] == SOURCE_SNN
    assert cf.variables.find_log("pid_rate.roll_outP").get() != 0.0
    x, y, z = flight.position()
    assert abs(z - 0.8) < 0.1 and abs(x) < 0.05 and abs(y) < 0.05  # one tick of extra delay still flies


def test_unplugging_the_stage_returns_to_the_stock_pid():
    cf = SimCrazyflie(seed=9)
    stage = EchoDeckStage(cf.stock_rate_stage)
    cf.set_rate_stage(stage)
    cf.advance(0.5)
    cf.hl_takeoff(0.5, 1.0)
    cf.advance(1.0)
    cf.set_rate_stage(None)
    cf.advance(0.5)
    assert cf.controller.last_rate.flown_by == (SOURCE_PID, SOURCE_PID, SOURCE_PID)
