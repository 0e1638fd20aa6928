"""The simulated SNN deck in the simulated Crazyflie's loop: ``deck_sim`` behind the firmware patch's UART.

``SnnPatch`` (``firmware/patch.py``, the patch's driver and rate hook) sends one request per 2 ms period to
a *port* and takes whatever reply bytes the port says have arrived. The ports here connect it to a
``deck_sim`` process (``deck_firmware/host/deck_sim.cpp``, the real deck logic) over its UART pty, and
model the serial line (8N1, ten bit times per byte)::

    request n leaves at     s_n  = max(t_n, crazyflie_tx_free)          t_n: the period's time
    at the deck at          a_n  = s_n + 18 * 10 / baud                 (391 us at 460 800 baud)
    reply starts at         r_n  = max(a_n + compute_latency, deck_tx_free)
    reply complete at       e_n  = r_n + 24 * 10 / baud                 (521 us) -> snn_link.on_reply(e_n)

``DeckSimPort`` delivers each reply at ``e_n`` on the simulator's clock. Requests are pipelined: request n
is written to the pty at period n and its reply read at period n+1 (it is due at ``e_n`` < ``t_n+1``), so
the deck computes while the simulator runs the next two ticks.

Lock step (headless, reproducible): ``deck_sim --lockstep 2000`` advances its clock only per request and
answers each one at once; the port blocks for the reply, and a deck that does not answer is an error.
Same seed, same deck weights: the same flight, bit for bit.

Real time (a cflib client attached, ``RealtimeRunner``): ``deck_sim`` on its wall clock (its link timeout,
lateness counters and USB server run on real time). The reply timing on the simulated wire is the model
above, not the host's pty and scheduling latency, which is not the deck's; a reply the deck does not
produce within ``REALTIME_REPLY_WAIT_S`` of wall time is lost (``lost_replies``), and the patch falls
back as it would on the Crazyflie.

Faults on demand (``port.fault``), applied to the replies of requests sent while set:
``SILENCE`` (the deck's TX line is dead: reply bytes lost), ``GARBAGE`` (line noise: each reply's bytes
replaced by as many seeded random bytes), ``LATE`` (each reply arrives one period later: it answers a
request that is no longer current).

In process (``inproc.py``): the same deck code stepped in the simulator's process, lock step, the same
bits without the ptys.

``DeckInTheLoop.start(cf, mode, weights)`` launches the deck (uploading weights over its USB line with
the ground station's deck client), attaches the port to ``cf.patch`` and cleans up on ``close()``.
"""

from __future__ import annotations

import enum
import math
import os
import random
import tempfile
import termios
import time
import tty
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from crazyflie_sim.deck.sim_process import DeckSim
from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DEFAULT_MODEL_WEIGHTS
from neurocf_common.protocols.uart import BAUD_DEFAULT, REPLY_LEN, REQUEST_LEN

PERIOD_US = 2000  # the attitude loop, 500 Hz
MODES = ("lockstep", "inproc", "realtime")
# 45 143 Cortex-M7 instructions per 3-axis step (docs/deck-firmware.md), about one per cycle at 600 MHz
DECK_COMPUTE_US = 75.0
# Real time: how long a period waits (wall clock) for a reply the deck owes before counting it lost. The
# host's scheduling of deck_sim is not the deck's timing, so a reply that comes within this is on time.
REALTIME_REPLY_WAIT_S = 0.05


class DeckBridgeError(UserFacingError):
    """deck_sim stopped answering or could not be reached."""


class Fault(enum.Enum):
    NONE = "none"
    SILENCE = "silence"
    GARBAGE = "garbage"
    LATE = "late"


@dataclass(frozen=True)
class WireTiming:
    """The UART between the Crazyflie and the deck (8N1) and the deck's time to answer."""

    baud: int = BAUD_DEFAULT
    compute_latency_us: float = DECK_COMPUTE_US

    @property
    def byte_us(self) -> float:
        return 10e6 / self.baud

    @property
    def request_us(self) -> float:
        return REQUEST_LEN * self.byte_us

    @property
    def reply_us(self) -> float:
        return REPLY_LEN * self.byte_us


class WireModel:
    """Both directions of the serial line: when a request reaches the deck and its reply is complete."""

    def __init__(self, timing: WireTiming) -> None:
        if timing.baud <= 0:
            raise ValueError(f"WireTiming.baud must be positive, got {timing.baud}")
        self.timing = timing
        self.cf_tx_free = 0.0
        self.deck_tx_free = 0.0

    def reply_complete_us(self, sent_us: float, deck_answer_us: float | None = None) -> float:
        """``e_n`` for a request sent at ``sent_us``; ``deck_answer_us`` replaces the modelled compute
        latency when the deck's real answer time is known (real time)."""
        t = self.timing
        start = max(sent_us, self.cf_tx_free)
        at_deck = start + t.request_us
        self.cf_tx_free = at_deck
        latency = t.compute_latency_us if deck_answer_us is None else deck_answer_us
        reply_start = max(at_deck + latency, self.deck_tx_free)
        self.deck_tx_free = reply_start + t.reply_us
        return self.deck_tx_free


class FaultyLine:
    """Applies the current fault to one reply: (arrival time, bytes) -> that, changed, or nothing."""

    def __init__(self, seed: int) -> None:
        self.fault = Fault.NONE
        self._rng = random.Random(seed)

    def apply(self, fault: Fault, t_us: float, data: bytes) -> tuple[float, bytes] | None:
        if fault is Fault.SILENCE:
            return None
        if fault is Fault.GARBAGE:
            return t_us, bytes(self._rng.getrandbits(8) for _ in data)
        if fault is Fault.LATE:
            return t_us + PERIOD_US, data
        return t_us, data


def _open_raw(path: str, wait_s: float) -> int:
    """The pty in raw mode; a read returns what is there, else waits up to ``wait_s`` (VMIN 0, VTIME in
    tenths of a second) for the first byte, so one system call both polls and waits."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = max(1, min(255, math.ceil(wait_s * 10)))
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
    except (OSError, termios.error) as exc:
        raise DeckBridgeError(f"cannot open deck_sim's UART {path}: {exc}") from exc
    return fd


class DeckSimPort:
    """The Crazyflie's UART to a ``deck_sim`` (see the module docstring): requests written at once,
    each reply read at the next period (pipelined) and delivered at its modelled arrival time.

    ``reply_wait_s``: how long (wall clock) to wait for a reply the deck owes. ``lost_is_error``: True
    (lock step) raises DeckBridgeError when it does not come, since a lock-step deck always answers;
    False (real time) counts it in ``lost_replies`` and goes on, and bytes that come later are delivered
    as the next reply, which the link then drops as stale by its sequence number."""

    def __init__(
        self,
        uart_path: str,
        timing: WireTiming | None = None,
        seed: int = 0,
        reply_wait_s: float = 5.0,
        lost_is_error: bool = True,
    ) -> None:
        self.fd = _open_raw(uart_path, reply_wait_s)
        self.path = uart_path
        self._wire = WireModel(timing or WireTiming())
        self._line = FaultyLine(seed)
        self.fault = Fault.NONE
        self.reply_wait_s = reply_wait_s
        self.lost_is_error = lost_is_error
        self._outstanding: deque[tuple[int, float, Fault]] = deque()  # (seq, reply complete at, fault then)
        self._arrived: deque[tuple[float, bytes]] = deque()  # in arrival order
        self._rx = bytearray()
        self.requests = 0
        self.replies = 0
        self.lost_replies = 0
        self.write_errors = 0

    def send(self, frame: bytes, now_us: int) -> None:
        self._collect()
        self._outstanding.append((frame[2], self._wire.reply_complete_us(now_us), self.fault))
        try:
            os.write(self.fd, frame)
        except OSError as exc:
            if self.lost_is_error:
                raise DeckBridgeError(f"deck_sim's UART {self.path} failed: {exc}") from exc
            # Real time: a UART into a deck that is gone (deck_sim stopped) transmits into the void, as on
            # the board; the missing replies make the patch fall back to the PID.
            self.write_errors += 1
        self.requests += 1

    def receive(self, now_us: int) -> list[tuple[int, bytes]]:
        self._collect()
        out = []
        arrived = self._arrived
        while arrived and arrived[0][0] <= now_us:
            t, data = arrived.popleft()
            out.append((int(t), data))
        return out

    def _collect(self) -> None:
        """Read the reply of every outstanding request (the deck answers each one, in order). A reply is
        matched to its request by its sequence number, so one lost in real time shifts nothing: the
        requests before it are lost, and a reply to a request already given up on is delivered with the
        newest one's timing (the link drops it as stale)."""
        outstanding = self._outstanding
        while outstanding:
            data = self._read_reply()
            if data is None:
                outstanding.popleft()
                self.lost_replies += 1
                continue
            self.replies += 1
            seqs = [entry[0] for entry in outstanding]
            if data[2] in seqs:
                for _ in range(seqs.index(data[2])):
                    outstanding.popleft()
                    self.lost_replies += 1
                _, t_rx, fault = outstanding.popleft()
            else:
                _, t_rx, fault = outstanding[-1]
            delivered = self._line.apply(fault, t_rx, data)
            if delivered is not None:
                self._insert(delivered)

    def _insert(self, item: tuple[float, bytes]) -> None:
        arrived = self._arrived
        if not arrived or arrived[-1][0] <= item[0]:
            arrived.append(item)
            return
        items = sorted([*arrived, item], key=lambda pair: pair[0])  # a late reply after a normal one
        arrived.clear()
        arrived.extend(items)

    def _read_reply(self) -> bytes | None:
        rx = self._rx
        deadline = time.monotonic() + self.reply_wait_s
        while len(rx) < REPLY_LEN:
            try:
                rx += os.read(self.fd, 4096)
            except OSError as exc:
                raise DeckBridgeError(f"deck_sim's UART {self.path} failed: {exc}") from exc
            if len(rx) < REPLY_LEN and time.monotonic() > deadline:
                if not self.lost_is_error:
                    return None
                raise DeckBridgeError(
                    f"deck_sim ({self.path}) did not answer request {self.requests} within "
                    f"{self.reply_wait_s:g} s (got {len(rx)} of {REPLY_LEN} bytes); is it still running?"
                )
        data = bytes(rx[:REPLY_LEN])
        del rx[:REPLY_LEN]
        return data

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def default_weights() -> Path | None:
    """The project's default model's blob when it exists (else the deck flies its compiled-in default)."""
    return DEFAULT_MODEL_WEIGHTS if DEFAULT_MODEL_WEIGHTS.is_file() else None


class DeckInTheLoop:
    """A simulated deck started, loaded with weights and attached to a simulated Crazyflie's patch.

    ``deck_sim`` is the ``DeckSim`` process (modes "lockstep" and "realtime") or None ("inproc": the
    deck's code in this process, ``inproc.py``)."""

    def __init__(self, cf, port, deck_sim: DeckSim | None, weights: Path | None, mode: str, tmp=None) -> None:
        self.cf = cf
        self.port = port
        self.deck_sim = deck_sim
        self.weights = weights
        self.mode = mode
        self._tmp = tmp

    @classmethod
    def start(
        cls,
        cf,
        mode: str = "lockstep",
        weights: Path | None = None,
        timing: WireTiming | None = None,
        flash: Path | None = None,
        seed: int | None = None,
    ) -> DeckInTheLoop:
        """``mode``: "lockstep" (deck_sim, headless), "inproc" (lock step in this process, same bits) or
        "realtime" (deck_sim on the wall clock). ``weights``: a ``.snnw`` blob to upload (None: the deck's
        compiled-in default weights). ``flash``: deck_sim's flash file (None: a fresh one in a temporary
        directory, so every run starts from the same deck)."""
        if cf.patch is None:
            raise DeckBridgeError("this simulated Crazyflie has no SNN deck: use SimConfig(teensy_deck=True)")
        if mode not in MODES:
            raise DeckBridgeError(f"deck mode must be one of {', '.join(MODES)}, not {mode!r}")
        seed = cf.seed if seed is None else seed
        if mode == "inproc":
            from crazyflie_sim.deck.inproc import InprocDeck, InprocDeckPort, InprocUsb

            deck = InprocDeck(PERIOD_US)
            try:
                if weights is not None:
                    upload_weights(InprocUsb(deck), Path(weights), "in-process deck")
            except BaseException:
                deck.close()
                raise
            port = InprocDeckPort(deck, timing, seed)
            with cf.lock:
                cf.patch.attach(port)
            return cls(cf, port, None, weights, mode)
        tmp = None
        if flash is None:
            tmp = tempfile.TemporaryDirectory(prefix="deck_sim_")
            flash = Path(tmp.name) / "flash.bin"
        process = DeckSim.start(flash, lockstep_us=PERIOD_US if mode == "lockstep" else None)
        try:
            if weights is not None:
                _upload_over_pty(process, Path(weights))
            if mode == "lockstep":
                port = DeckSimPort(process.uart, timing, seed)
            else:
                port = DeckSimPort(process.uart, timing, seed, REALTIME_REPLY_WAIT_S, lost_is_error=False)
        except BaseException:
            process.stop()
            if tmp is not None:
                tmp.cleanup()
            raise
        with cf.lock:
            cf.patch.attach(port)
        return cls(cf, port, process, weights, mode, tmp)

    def close(self) -> None:
        with self.cf.lock:
            if self.cf.patch.port is self.port:
                self.cf.patch.attach(None)
        self.port.close()
        if self.deck_sim is not None:
            self.deck_sim.stop()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> DeckInTheLoop:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _upload_over_pty(process: DeckSim, blob_path: Path) -> None:
    import serial

    try:
        port = serial.Serial(process.usb, baudrate=115200, timeout=0.02)
    except (OSError, serial.SerialException) as exc:
        raise DeckBridgeError(f"cannot open deck_sim's USB serial port {process.usb}: {exc}") from exc
    try:
        upload_weights(port, blob_path, process.usb)
    finally:
        port.close()


def upload_weights(port, blob_path: Path, name: str) -> None:
    """Upload a weight blob over a deck's USB line with the ground station's deck client."""
    from neurocf_common.protocols.usb_client import DeckClient

    try:
        blob = blob_path.read_bytes()
    except OSError as exc:
        raise DeckBridgeError(f"cannot read the weights {blob_path}: {exc}") from exc
    DeckClient(port, name=name, timeout_s=5.0).upload(blob)
