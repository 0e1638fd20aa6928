"""``sim://N``: a cflib link driver that talks, in process, to simulated Crazyflie number N.

``register_sim_driver(fleet)`` puts a driver class bound to ``fleet`` into cflib 0.1.34's driver list
(``cflib.crtp.CLASSES``, which ``init_drivers()`` fills and ``get_link_driver`` / ``scan_interfaces``
walk), replacing any sim driver registered before. The fleet holds the simulated Crazyflies, one per
index, each with its realtime runner and its link; it starts one on first use of its URI, or serves one
the caller attached. ``scan_interfaces()`` lists the fleet's URIs (``sim://0`` at least).

Like the radio driver, and unlike cflib's UDP driver, this driver ``needs_resending``: cflib then resends
every request whose answer does not arrive within 0.2 s, so a lossy link still connects. Link loss is
detected the radio's way: a poll every 5 ms is one radio transfer with 3 automatic retries, and after
100 unacknowledged transfers in a row (0.5 s) the driver reports ``Too many packets lost`` through cflib's
link-error callback, which cflib turns into ``connection_lost`` and ``disconnected``. Each transfer also
feeds cflib's link quality (``link_statistics.link_quality_updated``) as the radio's statistics do:
the mean over the last 100 transfers of ``(10 - retries) * 10`` percent, a lost transfer counting 10.
Each acknowledged transfer is a (poll) packet the Crazyflie received: it tells the Crazyflie the link is
up (``SimLink.heard_from_ground``), as the radio's empty packets do for the firmware's ``crtpIsConnected``.
"""

from __future__ import annotations

import queue
import re
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import cflib.crtp
from cflib.crtp.crtpdriver import CRTPDriver
from cflib.crtp.crtpstack import CRTPPacket
from cflib.crtp.exceptions import WrongUriType

from crazyflie_sim.crtp.link_faults import LinkFaults
from crazyflie_sim.crtp.packets import Packet
from crazyflie_sim.crtp.radio_link import SimLink
from crazyflie_sim.crtp.target import SimTarget

URI_PATTERN = re.compile(r"^sim://(\d+)$")
POLL_PERIOD_S = 0.005
TRANSFERS_BEFORE_LOST = 100


def parse_sim_uri(uri: str) -> int:
    """The Crazyflie index of a ``sim://N`` URI; WrongUriType for other schemes."""
    if not uri.startswith("sim://"):
        raise WrongUriType("Not a sim URI")
    match = URI_PATTERN.match(uri)
    if match is None:
        raise ValueError(f"malformed simulator URI {uri!r}: expected sim://N with N a number, e.g. sim://0")
    return int(match.group(1))


def default_factory(index: int, usd_root=None):
    """A sim-fw SimCrazyflie seeded with its index, stepped in real time by its RealtimeRunner; with
    ``usd_root`` it carries the µSD-card deck, its card ``usd_root/index`` (``usd.card_dir``)."""
    from crazyflie_sim.firmware.crazyflie import SimCrazyflie
    from crazyflie_sim.firmware.sim_config import SimConfig
    from crazyflie_sim.firmware.usd import card_dir
    from crazyflie_sim.sim_time import RealtimeRunner

    card = card_dir(usd_root, index) if usd_root is not None else None
    sim = SimCrazyflie(SimConfig(usd_dir=card), seed=index)
    runner = RealtimeRunner(sim)
    runner.start()
    return sim, runner


@dataclass
class FleetEntry:
    sim: SimTarget
    link: SimLink
    runner: object | None  # anything with stop(); stopped when the fleet closes


class SimFleet:
    """The simulated Crazyflies that ``sim://`` URIs reach, by index."""

    def __init__(self, factory: Callable[[int], tuple[SimTarget, object | None]] = default_factory) -> None:
        self._factory = factory
        self._entries: dict[int, FleetEntry] = {}
        self._lock = threading.Lock()

    def attach(self, index: int, sim: SimTarget, runner=None, faults: LinkFaults | None = None) -> SimLink:
        """Serve ``sim`` at ``sim://index`` (the caller keeps stepping it unless it passes its runner)."""
        with self._lock:
            if index in self._entries:
                raise ValueError(f"sim://{index} already has a simulated Crazyflie")
            entry = FleetEntry(sim, SimLink(sim, faults), runner)
            self._entries[index] = entry
            return entry.link

    def link(self, index: int) -> SimLink:
        with self._lock:
            entry = self._entries.get(index)
            if entry is None:
                sim, runner = self._factory(index)
                entry = FleetEntry(sim, SimLink(sim), runner)
                self._entries[index] = entry
            return entry.link

    def sim(self, index: int) -> SimTarget:
        return self.link(index).sim

    def runner(self, index: int) -> object | None:
        """What the factory returned beside Crazyflie ``index`` (its runner, or the runner and its deck)."""
        self.link(index)
        with self._lock:
            return self._entries[index].runner

    def faults(self, index: int) -> LinkFaults:
        return self.link(index).faults

    def uris(self) -> list[str]:
        with self._lock:
            indices = sorted(set(self._entries) | {0})
        return [f"sim://{index}" for index in indices]

    def close(self) -> None:
        with self._lock:
            entries, self._entries = list(self._entries.values()), {}
        for entry in entries:
            entry.link.stop()
            if entry.runner is not None:
                entry.runner.stop()


class SimDriver(CRTPDriver):
    """cflib driver for ``sim://N``; ``fleet`` is set on the subclass register_sim_driver makes."""

    fleet: SimFleet

    def __init__(self) -> None:
        super().__init__()
        self.needs_resending = True
        self._link: SimLink | None = None
        self._in_queue: queue.Queue[Packet | None] = queue.Queue()
        self._error_callback = None
        self._statistics_callback = None
        self._watchdog: threading.Thread | None = None
        self._closing = threading.Event()

    def connect(self, uri, radio_link_statistics_callback, link_error_callback):
        index = parse_sim_uri(uri)
        if self._link is not None:
            raise Exception("Link already open!")
        self._error_callback = link_error_callback
        self._statistics_callback = radio_link_statistics_callback
        self._link = self.fleet.link(index)
        self._link.attach(self._in_queue.put)
        self._closing.clear()
        self._watchdog = threading.Thread(target=self._watch_link, name="sim-driver-watchdog", daemon=True)
        self._watchdog.start()

    def _watch_link(self) -> None:
        misses = 0
        quality = deque(maxlen=100)
        while not self._closing.wait(POLL_PERIOD_S):
            link = self._link
            if link is None:
                return
            retries = link.faults.transfer_retries()
            misses = 0 if retries is not None else misses + 1
            if retries is not None:
                link.heard_from_ground()
            # cflib's RadioLinkStatistics: quality = mean over 100 transfers of (10 - retries) * 10.
            quality.append(10 - (retries if retries is not None else 10))
            statistics_callback = self._statistics_callback
            if statistics_callback is not None:
                statistics_callback({"link_quality": sum(quality) / len(quality) * 10.0})
            if misses >= TRANSFERS_BEFORE_LOST:
                callback = self._error_callback
                if callback is not None:
                    callback("Too many packets lost")
                return

    def send_packet(self, pk):
        # cflib holds its send lock around this call and releases it only if we return: never raise.
        link = self._link
        if link is not None:
            link.send(Packet(pk.port, pk.channel, bytes(pk.data)))

    def receive_packet(self, wait=0):
        if self._closing.is_set():
            return None
        try:
            if wait == 0:
                packet = self._in_queue.get(False)
            elif wait < 0:
                packet = self._in_queue.get(True)
            else:
                packet = self._in_queue.get(True, wait)
        except queue.Empty:
            return None
        if packet is None:  # close() wakes cflib's receiving thread so it can stop at once
            return None
        return CRTPPacket(packet.header, packet.data)

    def close(self):
        self._closing.set()
        link, self._link = self._link, None
        if link is not None:
            link.detach()
        self._in_queue.put(None)
        watchdog = self._watchdog
        if watchdog is not None and watchdog is not threading.current_thread():
            watchdog.join(timeout=1.0)
        self._error_callback = None
        self._statistics_callback = None

    def get_status(self):
        return "Simulated Crazyflie link"

    def get_name(self):
        return "sim"

    def scan_interface(self, address=None):
        return [[uri, ""] for uri in self.fleet.uris()]

    def get_help(self):
        return "sim://N: simulated Crazyflie number N, in this process"


def register_sim_driver(fleet: SimFleet | None = None, registration: object = None) -> SimFleet:
    """Make ``sim://`` URIs reach ``fleet`` (a new one if None) through cflib; returns the fleet.
    ``registration``: what ``crazyflie_sim.register`` made of it, kept on the driver class so a later
    call can find the fleet in force."""
    fleet = fleet if fleet is not None else SimFleet()
    bound = type("BoundSimDriver", (SimDriver,), {"fleet": fleet, "registration": registration})
    unregister_sim_driver()
    cflib.crtp.CLASSES.append(bound)
    return fleet


def unregister_sim_driver() -> None:
    """Take every sim driver out of cflib's driver list (``sim://`` URIs then match no driver)."""
    cflib.crtp.CLASSES[:] = [cls for cls in cflib.crtp.CLASSES if not issubclass(cls, SimDriver)]
