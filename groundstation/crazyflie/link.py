"""The link to a Crazyflie (radio, USB, UDP, or a simulator registered with cflib) with timeouts and events.

cflib's ``SyncCrazyflie.open_link()`` waits forever on a silent peer. ``connect`` instead calls
``Crazyflie.open_link`` and waits on an Event set by the ``fully_connected`` / ``connection_failed``
callbacks, for at most ``timeout_s``; on timeout it closes the link and raises ``LinkError`` saying what
to check (the failed link is closed on a background thread, so the caller waits no longer than
``timeout_s``). Everything cflib reports afterwards (link quality, battery ``pm.vbat``, loss, disconnection)
is published as an event on the link's ``EventBus`` (see events.py) rather than acted on in cflib's
threads.

cflib prints some diagnostics to stdout ("Cannot find a Crazyradio Dongle"). ``cflib_output_to_log``
redirects stdout into the ``logging`` log around the cflib calls that do so, so they never reach the
terminal or the TUI's screen. ``scan`` asks each cflib driver separately, so one that cannot probe (no
Crazyradio, no USB permission) is reported in ``ScanResult.notes`` while the others still answer.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig

from groundstation.crazyflie.events import Battery, EventBus, LinkEvent, LinkQuality
from neurocf_common.errors import UserFacingError

logger = logging.getLogger(__name__)

DEFAULT_TIMEOUT_S = 10.0
BATTERY_PERIOD_MS = 1000


class LinkError(UserFacingError):
    """The link could not be opened or was lost."""


class _LogWriter(io.TextIOBase):
    """A text stream that sends each complete line to a logger (and keeps them for the caller)."""

    def __init__(self, target: logging.Logger) -> None:
        self._target = target
        self._pending = ""
        self.lines: list[str] = []

    def write(self, text: str) -> int:
        self._pending += text
        *complete, self._pending = self._pending.split("\n")
        for line in complete:
            self._emit(line)
        return len(text)

    def flush(self) -> None:
        if self._pending:
            self._emit(self._pending)
            self._pending = ""

    def _emit(self, line: str) -> None:
        if line.strip():
            self.lines.append(line.strip())
            self._target.info("cflib: %s", line.strip())


@contextlib.contextmanager
def cflib_output_to_log(target: logging.Logger = logger) -> Iterator[_LogWriter]:
    """Redirect stdout into ``target`` for the duration; yields the writer, whose ``lines`` were caught."""
    writer = _LogWriter(target)
    with contextlib.redirect_stdout(writer):
        try:
            yield writer
        finally:
            writer.flush()


def ensure_drivers() -> None:
    """Initialise cflib's drivers once (``init_drivers`` appends on every call).

    A simulator registered before (``crazyflie_sim.register``) has already done this and appended its
    own driver; either way cflib's list then holds every driver this process can use."""
    cflib_logger = logging.getLogger("cflib")
    if not any(isinstance(h, logging.NullHandler) for h in cflib_logger.handlers):
        # without any handler, Python's last-resort handler prints cflib's warnings (with tracebacks) on
        # stderr; a NullHandler keeps them in the logging tree for whoever configures logging
        cflib_logger.addHandler(logging.NullHandler())
    with cflib_output_to_log():
        if not cflib.crtp.CLASSES:
            cflib.crtp.init_drivers()


@dataclass
class ScanResult:
    uris: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class _CollectWarnings(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


SIMULATOR_DRIVER_NAME = "sim"  # what a registered simulator's driver answers to get_name()


def scan(address: int | None = None, include_simulator: bool = True) -> ScanResult:
    """Every Crazyflie the drivers can see, and a note for each driver that could not probe; a registered
    simulator's Crazyflies only with ``include_simulator``."""
    ensure_drivers()
    result = ScanResult()
    cflib_logger = logging.getLogger("cflib")
    for driver_class in list(cflib.crtp.CLASSES):
        driver = driver_class()
        if not include_simulator and driver.get_name() == SIMULATOR_DRIVER_NAME:
            continue
        name = driver_class.__name__.removesuffix("Driver").lower() or driver_class.__name__
        collector = _CollectWarnings()
        cflib_logger.addHandler(collector)
        try:
            with cflib_output_to_log() as output:
                found = driver.scan_interface(address)
        except Exception as exc:  # noqa: BLE001 - any driver failure is a note, the scan goes on
            result.notes.append(f"{name}: could not scan ({type(exc).__name__}: {exc})")
            continue
        finally:
            cflib_logger.removeHandler(collector)
        result.uris.extend(entry[0] for entry in found)
        complaints = output.lines + collector.messages
        if complaints and not found:
            result.notes.append(f"{name}: not probed ({'; '.join(complaints)})")
    return result


class Link:
    """An open link: the cflib ``Crazyflie``, its URI and its event bus."""

    def __init__(
        self, uri: str, crazyflie: Crazyflie, bus: EventBus, timeout_s: float, cache_dir: Path | None = None
    ) -> None:
        self.uri = uri
        self.cache_dir = cache_dir
        self.cf = crazyflie
        self.bus = bus
        self.timeout_s = timeout_s
        self._battery: LogConfig | None = None

    def start_battery(self, period_ms: int = BATTERY_PERIOD_MS) -> bool:
        """Publish ``Battery`` events from ``pm.vbat``; False when the firmware does not log it."""
        toc = self.cf.log.toc.toc if self.cf.log.toc else {}
        if "vbat" not in toc.get("pm", {}):
            return False
        config = LogConfig(name="battery", period_in_ms=period_ms)
        config.add_variable("pm.vbat", "float")
        uri, bus = self.uri, self.bus
        config.data_received_cb.add_callback(
            lambda _t, data, _c: bus.publish(Battery(uri, float(data["pm.vbat"])))
        )
        self.cf.log.add_config(config)
        config.start()
        self._battery = config
        return True

    def close(self) -> None:
        with cflib_output_to_log():
            if self._battery is not None:
                with contextlib.suppress(Exception):
                    self._battery.delete()
                self._battery = None
            self.cf.close_link()

    def reconnect(self, timeout_s: float | None = None) -> Link:
        """Close this link and open a new one to the same URI on the same bus."""
        self.close()
        return connect(self.uri, timeout_s or self.timeout_s, bus=self.bus, cache_dir=self.cache_dir)

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _failure_summary(message: str) -> str:
    """cflib's failure text (often with a traceback) as one line: the first line and the exception."""
    lines = [line.strip() for line in message.strip().splitlines() if line.strip()]
    if not lines:
        return "unknown error"
    summary = lines[0]
    cause = next((line.removeprefix("Exception:") for line in lines[1:] if line.startswith("Exception:")), "")
    if cause:
        summary += f" ({cause})"
    if "Connection refused" in message:
        summary += "; nothing listens there: is the simulator running (groundstation sim serve)?"
    return summary


def _close_in_background(cf: Crazyflie) -> None:
    """Close a link that never came up without making the caller wait.

    cflib's drivers join their threads on close (the UDP driver takes about 2 s on a silent peer), which
    would push a failed connect past its timeout; the close still runs to completion, on its own thread.
    """

    def close() -> None:
        with contextlib.suppress(Exception):
            cf.close_link()

    threading.Thread(target=close, name="cflib-close", daemon=True).start()


def default_cache_dir() -> Path | None:
    """Where cflib keeps TOC caches (``$XDG_CACHE_HOME/neuro-crazyflie/toc``); None when not writable."""
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = root / "neuro-crazyflie" / "toc"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


def connect(
    uri: str,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    bus: EventBus | None = None,
    cache_dir: Path | None = None,
    use_cache: bool = True,
) -> Link:
    """Open ``uri`` and wait until cflib has the TOCs and parameters; LinkError after ``timeout_s``."""
    ensure_drivers()
    bus = bus if bus is not None else EventBus()
    cache = cache_dir if cache_dir is not None else default_cache_dir() if use_cache else None
    cf = Crazyflie(rw_cache=str(cache) if cache else None)
    done = threading.Event()
    failure: list[str] = []

    def on_connected(_uri: str) -> None:
        done.set()

    def on_failed(_uri: str, message: str) -> None:
        failure.append(_failure_summary(message))
        bus.publish(LinkEvent("failed", uri, failure[-1]))
        done.set()

    cf.fully_connected.add_callback(on_connected)
    cf.connection_failed.add_callback(on_failed)
    cf.connection_lost.add_callback(lambda _u, msg: bus.publish(LinkEvent("lost", uri, str(msg))))
    cf.disconnected.add_callback(lambda _u: bus.publish(LinkEvent("disconnected", uri)))
    statistics = cf.link_statistics
    statistics.link_quality_updated.add_callback(lambda q: bus.publish(LinkQuality(uri, percent=float(q))))
    statistics.latency_updated.add_callback(lambda ms: bus.publish(LinkQuality(uri, latency_ms=float(ms))))
    bus.publish(LinkEvent("connecting", uri))
    with cflib_output_to_log() as output:
        cf.open_link(uri)
    finished = done.wait(timeout_s)
    if failure or not finished:
        _close_in_background(cf)
        if failure:
            extra = f" ({'; '.join(output.lines)})" if output.lines else ""
            raise LinkError(f"cannot connect to {uri}: {failure[0]}{extra}")
        raise LinkError(
            f"no answer from {uri} within {timeout_s:g} s: check that the Crazyflie is powered and in range,"
            " or that the simulator serves this URI (groundstation sim serve)"
        )
    bus.publish(LinkEvent("connected", uri))
    return Link(uri, cf, bus, timeout_s, cache)
