"""Flight tests on a connected Crazyflie: ``fly_runs`` flies a sequence's repetitions and keeps each run.

Before the first run: the high-level commander is enabled (``commander.enHighLevel = 1``), the
controller is chosen (flight/controller.py), the Crazyflie is armed and made ready (flight/readiness.py),
the setpoint priority is relaxed (an earlier cflib session's close leaves a zero low-level setpoint that
would outrank the take-off) and, for external positions, the estimator is reset (``kalman.resetEstimation``
1 then 0) once positions flow (flight/position_feeds.py). Each run is written as it ends.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

from groundstation.crazyflie.link import Link, cflib_output_to_log
from groundstation.crazyflie.params import has_param, set_param
from groundstation.crazyflie.simulator_access import SimulatorAccess
from groundstation.flight.cflib_adapters import CflibCommander, SessionTelemetry
from groundstation.flight.controller import CONTROLLER_PARAM, require_pid_controller, select_controller
from groundstation.flight.position_feeds import position_feed
from groundstation.flight.readiness import wait_until_ready
from groundstation.flight.runner import FlightRunner, MonotonicClock
from groundstation.flight.runs import keep_run
from groundstation.flight.sequence import Sequence
from groundstation.flight.trace import FlightTrace
from groundstation.telemetry.log_config import load_preset, resolve
from groundstation.telemetry.session import LogSession
from groundstation.telemetry.toc import toc_from_crazyflie
from neurocf_common.cancel import CancelToken
from neurocf_common.progress import ProgressCallback, ProgressEvent, ignore_progress


@dataclass
class FlyOptions:
    controller: str
    runs: int
    out_dir: Path | None = None
    controller_param: str = CONTROLLER_PARAM
    log_preset: str = "flight"
    replay: Path | None = None
    mocap: tuple[str, str, str] | None = None  # system, host, rigid body


def fly_runs(
    link: Link,
    sequence: Sequence,
    options: FlyOptions,
    progress: ProgressCallback = ignore_progress,
    cancel: CancelToken | None = None,
    cut: CancelToken | None = None,
    simulator: SimulatorAccess | None = None,
) -> tuple[list[FlightTrace], list[str]]:
    """Fly ``options.runs`` repetitions; each run is written as it ends. Returns the traces and notes.
    ``cancel`` lands the run in the air and flies no further runs; ``cut`` (the operator's second
    request) cuts the motors at any height (``FlightRunner``). ``simulator``: what a registered simulator
    offers (the ``sim`` position source's ground truth)."""
    cancel = cancel if cancel is not None else CancelToken()
    cut = cut if cut is not None else CancelToken()
    cf, clock, notes = link.cf, MonotonicClock(), []
    resolved = resolve(load_preset(options.log_preset), toc_from_crazyflie(cf))
    notes.extend(resolved.notes)
    with cflib_output_to_log():
        if has_param(cf, "commander.enHighLevel"):
            set_param(cf, "commander.enHighLevel", 1)
        if options.controller == "snn":
            require_pid_controller(cf)
        note = select_controller(cf, options.controller, options.controller_param)
        if note:
            notes.append(note)
        failsafe_was = arm_failsafe(cf)
        arming = getattr(cf, "supervisor", None) or cf.platform
        arming.send_arming_request(True)
        # cflib's close_link sends a zero low-level setpoint, whose priority outranks every high-level
        # setpoint until relaxed (commander.c): after any earlier session the take-off would be ignored.
        cf.commander.send_notify_setpoint_stop()
        note = wait_until_ready(cf, arming)
        if note:
            notes.append(note)
    feed, closer = position_feed(link, sequence, options, clock, simulator)
    if (
        feed is not None
        and sequence.position_source in ("mocap", "csv")
        and has_param(cf, "kalman.resetEstimation")
    ):
        clock.sleep(0.5)
        feed()
        set_param(cf, "kalman.resetEstimation", 1)
        set_param(cf, "kalman.resetEstimation", 0)
        clock.sleep(1.0)
    link.start_battery()
    session = LogSession(cf, resolved, link.bus)
    session.start()
    traces: list[FlightTrace] = []
    progress(
        ProgressEvent("started", "fly", 0.0, f"{sequence.name}: {options.runs} runs of {options.controller}")
    )
    try:
        for index in range(1, options.runs + 1):
            runner = FlightRunner(
                sequence, CflibCommander(cf), SessionTelemetry(session), clock, feed, cancel=cancel, cut=cut
            )
            trace = runner.fly(options.controller)
            traces.append(trace)
            if options.out_dir is not None:
                path, note = keep_run(options.out_dir, index, trace, sequence.name)
                notes.append(
                    f"run {index}: {'FAILED (' + trace.failure + ')' if trace.failed else 'ok'} -> {path}"
                    + (f" ({note})" if note else "")
                )
            progress(
                ProgressEvent("progress", "fly", index / options.runs, f"run {index} of {options.runs} done")
            )
            if cancel.cancelled or cut.cancelled:
                notes.append(f"aborted ({cancel.reason or cut.reason}): no further runs")
                break
            if trace.failed and "link" in trace.failure:
                break
    finally:
        session.stop()
        if closer is not None:
            closer()
        disarm_failsafe(cf, failsafe_was)
    for name, counters in session.merger.counters.items():
        notes.append(
            f"telemetry {name}: {counters.received} received, {counters.dropped} dropped,"
            f" {counters.late} late, delay mean {counters.mean_delay_ms:.0f} ms,"
            f" max {counters.max_delay_ms:.0f} ms"
        )
    notes.extend(session.errors)
    failed = sum(t.failed for t in traces)
    progress(
        ProgressEvent(
            "failed" if failed else "finished", "fly", 1.0, f"{failed} of {len(traces)} runs failed"
        )
    )
    return traces, notes


FAILSAFE_ARM_PARAM = "snn_safe.arm"  # the patch's link-loss landing for every flight (cf_firmware_patch)


def arm_failsafe(cf) -> str | None:
    """Arm the patch's link-loss landing for the flights ``fly`` makes, with either controller: a flight
    flown from the ground station has lost its motion-capture positions with its radio, and the stock
    firmware would hover on under the high-level commander. Returns the value to restore (None: no patch)."""
    if not has_param(cf, FAILSAFE_ARM_PARAM):
        return None
    previous = cf.param.get_value(FAILSAFE_ARM_PARAM)
    set_param(cf, FAILSAFE_ARM_PARAM, 1)
    return previous


def disarm_failsafe(cf, previous: str | None) -> None:
    """Put ``snn_safe.arm`` back after the runs, so a later flight without radio is not landed by it (on
    a lost link this cannot reach the Crazyflie, which then stays armed until it reboots)."""
    if previous is None:
        return
    # the link may be gone; the flights are over either way
    with contextlib.suppress(Exception), cflib_output_to_log():
        set_param(cf, FAILSAFE_ARM_PARAM, int(float(previous)))
