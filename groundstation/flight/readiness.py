"""Wait until the Crazyflie's supervisor lets it fly, before the first take-off of a flight test.

The firmware's supervisor (``supervisor.c``) publishes its state as the log variable ``supervisor.info``;
the bits used here (2026.08):

    0x0001  can be armed (pre-flight checks passed)     0x0020  tumbled
    0x0002  armed                                       0x0040  locked (needs a restart)
    0x0008  can fly                                     0x0080  crashed (needs crash recovery)

A high-level take-off sent while the supervisor cannot fly is dropped without a reply, and the run would
only fail seconds later as "did not take off". So: read ``supervisor.info`` at 10 Hz; repeat the arming
request every 0.5 s while the Crazyflie can be armed but is not; return once it can fly, or raise with
the state in words after ``timeout_s``. Firmware without the variable is not waited for.
"""

from __future__ import annotations

import threading
import time

from neurocf_common.errors import UserFacingError

CAN_BE_ARMED, ARMED, CAN_FLY, TUMBLED, LOCKED, CRASHED = 0x0001, 0x0002, 0x0008, 0x0020, 0x0040, 0x0080
_WORDS = (
    (CAN_BE_ARMED, "can be armed"),
    (ARMED, "armed"),
    (CAN_FLY, "can fly"),
    (TUMBLED, "tumbled"),
    (LOCKED, "locked: restart the Crazyflie"),
    (CRASHED, "crashed: send crash recovery or restart"),
)
REARM_PERIOD_S = 0.5


def describe_supervisor(info: int) -> str:
    """``supervisor.info`` in words, e.g. "0x0003 (can be armed, armed)"."""
    words = [text for bit, text in _WORDS if info & bit] or ["not ready: pre-flight checks pending"]
    return f"0x{info:04x} ({', '.join(words)})"


def wait_until_ready(cf, arming, timeout_s: float = 5.0) -> str | None:
    """Block until ``supervisor.info`` says "can fly"; returns a note when the firmware has no such
    variable (nothing waited for), None when ready; raises UserFacingError on timeout or a lock."""
    from cflib.crazyflie.log import LogConfig

    toc = cf.log.toc.toc if cf.log.toc is not None else {}
    if "info" not in toc.get("supervisor", {}):
        return "the firmware logs no supervisor.info: not waiting for it to be ready to fly"
    latest: list[int] = []
    arrived = threading.Event()

    def on_data(_timestamp, data, _config) -> None:
        latest[:] = [int(data["supervisor.info"])]
        arrived.set()

    config = LogConfig("gs_ready", 100)
    config.add_variable("supervisor.info", "uint16_t")
    config.data_received_cb.add_callback(on_data)
    cf.log.add_config(config)
    config.start()
    try:
        deadline = time.monotonic() + timeout_s
        next_arming = 0.0
        while time.monotonic() < deadline:
            arrived.wait(0.1)
            arrived.clear()
            if not latest:
                continue
            info = latest[0]
            if info & CAN_FLY:
                return None
            if info & (LOCKED | CRASHED):
                raise UserFacingError(f"the Crazyflie cannot fly: supervisor {describe_supervisor(info)}")
            if info & CAN_BE_ARMED and not info & ARMED and time.monotonic() >= next_arming:
                arming.send_arming_request(True)
                next_arming = time.monotonic() + REARM_PERIOD_S
        state = describe_supervisor(latest[0]) if latest else "no supervisor.info received"
        raise UserFacingError(f"the Crazyflie is not ready to fly after {timeout_s:g} s: {state}")
    finally:
        config.delete()
