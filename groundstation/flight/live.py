"""Flight tests on a connected Crazyflie: the cflib side of the runner's interfaces, and ``fly_runs``.

Before the first run: the high-level commander is enabled (``commander.enHighLevel = 1``), the
controller is chosen through ``CONTROLLER_PARAM`` (1 = SNN, 0 = stock PID; the firmware patch's
switch), the Crazyflie is armed, the setpoint priority is relaxed (an earlier cflib session's close
leaves a zero low-level setpoint that would outrank the take-off) and, for external positions, the
estimator is reset (``kalman.resetEstimation`` 1 then 0) once positions flow. Position sources (``x, y,
z`` columns):

- ``onboard``: the state estimate (``stateEstimate.*``);
- ``mocap``: a motion-capture system through the optional ``motioncapture`` library; each frame's rigid
  body is sent as ``extpose`` (``extpos`` when it has no orientation), as cflib's examples do;
- ``csv``: a replay file (``time_s,x,y,z``) sent as ``extpos`` at its times;
- ``sim``: the in-process simulator's ground truth (``sim://`` URIs only).
"""

from __future__ import annotations

import csv
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from groundstation.flight.readiness import wait_until_ready
from groundstation.flight.runner import FlightRunner, MonotonicClock
from groundstation.flight.runs import keep_run
from groundstation.flight.sequence import Sequence
from groundstation.flight.trace import FlightTrace
from groundstation.link import Link, cflib_output_to_log
from groundstation.telemetry.config import load_preset, resolve
from groundstation.telemetry.session import LogSession
from groundstation.telemetry.toc import toc_from_crazyflie
from neurocf_common.cancel import CancelToken
from neurocf_common.errors import UserFacingError
from neurocf_common.progress import ProgressCallback, ProgressEvent, ignore_progress

CONTROLLER_PARAM = "snn_ctl.enable"  # the firmware patch's master switch (cf_firmware_patch/variables.yaml)
CONTROLLER_VALUES = {"snn": 1, "pid": 0}
PARAM_TIMEOUT_S = 2.0


class CflibCommander:
    """The runner's Commander over cflib's HighLevelCommander."""

    def __init__(self, cf) -> None:
        self._hlc = cf.high_level_commander

    def takeoff(self, absolute_height_m: float, duration_s: float) -> None:
        with cflib_output_to_log():  # cflib prints its protocol-version warnings
            self._hlc.takeoff(absolute_height_m, duration_s)

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None:
        with cflib_output_to_log():
            self._hlc.go_to(x, y, z, yaw, duration_s, relative=False)

    def land(self, absolute_height_m: float, duration_s: float) -> None:
        with cflib_output_to_log():
            self._hlc.land(absolute_height_m, duration_s)

    def stop(self) -> None:
        with cflib_output_to_log():
            self._hlc.stop()


class SessionTelemetry:
    """The runner's Telemetry over a LogSession (which also collects the link's other events)."""

    def __init__(self, session: LogSession) -> None:
        self._session = session

    def poll(self) -> tuple[list, list]:
        samples = self._session.pump()
        events, self._session.other_events = self._session.other_events, []
        return samples, events


def set_param(cf, name: str, value: float, timeout_s: float = PARAM_TIMEOUT_S) -> None:
    """Set a parameter and wait until the Crazyflie confirms it."""
    group, _, short = name.partition(".")
    confirmed = threading.Event()

    def updated(_name: str, _value: str) -> None:
        confirmed.set()

    cf.param.add_update_callback(group=group, name=short, cb=updated)
    try:
        cf.param.set_value(name, value)
        if not confirmed.wait(timeout_s):
            raise UserFacingError(f"the Crazyflie did not confirm {name} = {value} within {timeout_s:g} s")
    except KeyError as exc:
        raise UserFacingError(f"the firmware has no parameter {name}") from exc
    except AttributeError as exc:
        raise UserFacingError(f"parameter {name} is read-only") from exc
    finally:
        cf.param.remove_update_callback(group=group, name=short, cb=updated)


def has_param(cf, name: str) -> bool:
    group, _, short = name.partition(".")
    return short in (cf.param.toc.toc.get(group, {}) if cf.param.toc else {})


def select_controller(cf, controller: str, param: str = CONTROLLER_PARAM) -> str:
    """Switch the rate controller; returns a note when the stock PID is used on unpatched firmware."""
    if not has_param(cf, param):
        if controller == "pid":
            return f"the firmware has no {param}: flying its stock PID"
        raise UserFacingError(
            f"cannot fly the SNN: the firmware has no parameter {param} (flash the patched firmware,"
            " or name the switch with --controller-param)"
        )
    set_param(cf, param, CONTROLLER_VALUES[controller])
    return ""


class CsvReplay:
    """Positions from a ``time_s,x,y,z`` file, sent as extpos when their time comes."""

    def __init__(self, path: Path, cf, clock) -> None:
        try:
            with path.open(newline="", encoding="utf-8") as stream:
                rows = [r for r in csv.DictReader(stream)]
            self._rows = [(float(r["time_s"]), float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]
        except OSError as exc:
            raise UserFacingError(f"cannot read position replay {path}: {exc.strerror}") from exc
        except (KeyError, ValueError, TypeError) as exc:
            raise UserFacingError(
                f"{path}: a position replay needs numeric columns time_s,x,y,z ({exc})"
            ) from exc
        if not self._rows:
            raise UserFacingError(f"{path}: the position replay holds no rows")
        self._cf, self._clock, self._start, self._next = cf, clock, clock.now(), 0
        self._latest: tuple[float, float, float] | None = None

    def __call__(self) -> tuple[float, float, float] | None:
        elapsed = self._clock.now() - self._start
        while self._next < len(self._rows) and self._rows[self._next][0] <= elapsed:
            _, x, y, z = self._rows[self._next]
            self._cf.extpos.send_extpos(x, y, z)
            self._latest = (x, y, z)
            self._next += 1
        return self._latest


class MocapFeed:
    """A motion-capture rigid body streamed to the Crazyflie on a thread of its own."""

    def __init__(self, cf, system: str, host: str, body: str) -> None:
        try:
            import motioncapture
        except ImportError as exc:
            raise UserFacingError(
                "position source mocap needs the motioncapture package (pip install motioncapture)"
            ) from exc
        try:
            self._mocap = motioncapture.connect(system, {"hostname": host})
        except Exception as exc:  # noqa: BLE001 - the library raises plain RuntimeErrors
            raise UserFacingError(f"cannot connect to the {system} motion capture at {host}: {exc}") from exc
        self._cf, self._body = cf, body
        self._latest: tuple[float, float, float] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._stream, name="mocap", daemon=True)
        self._thread.start()

    def _stream(self) -> None:
        while not self._stop.is_set():
            self._mocap.waitForNextFrame()
            body = self._mocap.rigidBodies.get(self._body)
            if body is None:
                continue
            x, y, z = (float(v) for v in body.position)
            q = body.rotation
            if q is not None and all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
                self._cf.extpos.send_extpose(x, y, z, q.x, q.y, q.z, q.w)
            else:
                self._cf.extpos.send_extpos(x, y, z)
            self._latest = (x, y, z)

    def __call__(self) -> tuple[float, float, float] | None:
        return self._latest

    def close(self) -> None:
        self._stop.set()


def sim_truth_feed(uri: str) -> Callable[[], tuple[float, float, float] | None]:
    """Ground truth of the in-process simulator serving ``uri``."""
    if not uri.startswith("sim://"):
        raise UserFacingError(f"position source sim needs a sim:// URI, not {uri}")
    import cflib.crtp

    from groundstation.sim.crtp.sim_driver import SimDriver, parse_sim_uri

    drivers = [cls for cls in cflib.crtp.CLASSES if isinstance(cls, type) and issubclass(cls, SimDriver)]
    if not drivers:
        raise UserFacingError("no simulator is registered with cflib")
    sim = drivers[-1].fleet.sim(parse_sim_uri(uri))
    if not hasattr(sim, "true_state"):
        raise UserFacingError("this simulator does not expose its ground truth (true_state)")
    return lambda: tuple(float(v) for v in sim.true_state().position)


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
) -> tuple[list[FlightTrace], list[str]]:
    """Fly ``options.runs`` repetitions; each run is written as it ends. Returns the traces and notes.
    ``cancel`` lands the run in the air and flies no further runs; ``cut`` (the operator's second
    request) cuts the motors at any height (``FlightRunner``)."""
    cancel = cancel if cancel is not None else CancelToken()
    cut = cut if cut is not None else CancelToken()
    cf, clock, notes = link.cf, MonotonicClock(), []
    resolved = resolve(load_preset(options.log_preset), toc_from_crazyflie(cf))
    notes.extend(resolved.notes)
    with cflib_output_to_log():
        if has_param(cf, "commander.enHighLevel"):
            set_param(cf, "commander.enHighLevel", 1)
        note = select_controller(cf, options.controller, options.controller_param)
        if note:
            notes.append(note)
        arming = getattr(cf, "supervisor", None) or cf.platform
        arming.send_arming_request(True)
        # cflib's close_link sends a zero low-level setpoint, whose priority outranks every high-level
        # setpoint until relaxed (commander.c): after any earlier session the take-off would be ignored.
        cf.commander.send_notify_setpoint_stop()
        note = wait_until_ready(cf, arming)
        if note:
            notes.append(note)
    feed, closer = _position_feed(link, sequence, options, clock)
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


def _position_feed(link: Link, sequence: Sequence, options: FlyOptions, clock):
    source = sequence.position_source
    if source == "onboard":
        return None, None
    if source == "sim":
        return sim_truth_feed(link.uri), None
    if source == "csv":
        if options.replay is None:
            raise UserFacingError("position source csv needs --replay FILE.csv (columns time_s,x,y,z)")
        return CsvReplay(options.replay, link.cf, clock), None
    if options.mocap is None:
        raise UserFacingError(
            "position source mocap needs --mocap SYSTEM HOST BODY (e.g. optitrack 10.0.0.2 cf1)"
        )
    feed = MocapFeed(link.cf, *options.mocap)
    return feed, feed.close
