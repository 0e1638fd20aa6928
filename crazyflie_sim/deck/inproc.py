"""The deck's app logic in the simulator's own process: lock step without pty hops.

``deck_firmware/host/deck_inproc.cpp`` links the deck firmware's ``DeckApp`` (``deck_firmware/app`` and
``core``: the code ``deck_sim`` runs) into ``deck_firmware/build/host/libdeck_inproc.so`` behind a
four-function C API (built by ``make setup``, the deck's ``make host``, with deck_sim's flags plus
-fPIC); this module loads it with ctypes.

``InprocDeckPort`` is a port for ``SnnPatch`` like ``bridge.DeckSimPort`` in lock step: the deck answers
each request at once (its lock-step clock advances 2000 us per request, as ``deck_sim --lockstep
2000``) and the reply is delivered at the wire model's arrival time (``bridge.WireTiming``), with the same
faults. Its flights are bit for bit those of deck_sim in lock step (tests/sim_deck checks it); it saves the
two pty transfers and the process wake-ups of every 2 ms period. ``InprocUsb`` is a pyserial-like port on
the deck's USB line, so the ground station's ``DeckClient`` uploads weights to it unchanged.
"""

from __future__ import annotations

import ctypes
from collections import deque

from crazyflie_sim.deck.bridge import DeckBridgeError, Fault, FaultyLine, WireModel, WireTiming
from neurocf_common.paths import BUILD_HINT, DECK_INPROC_LIBRARY

OUT_CAPACITY = 8192


def _load() -> ctypes.CDLL:
    library = DECK_INPROC_LIBRARY
    if not library.is_file():
        raise DeckBridgeError(f"the in-process deck is not built ({library}): {BUILD_HINT}")
    lib = ctypes.CDLL(str(library))
    lib.dk_create.argtypes = [ctypes.c_uint32]
    lib.dk_create.restype = ctypes.c_void_p
    lib.dk_destroy.argtypes = [ctypes.c_void_p]
    lib.dk_destroy.restype = None
    io = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_uint32, ctypes.c_void_p, ctypes.c_uint32]
    for name in ("dk_uart", "dk_usb"):
        getattr(lib, name).argtypes = io
        getattr(lib, name).restype = ctypes.c_int32
    return lib


class InprocDeck:
    """One deck (its RAM, flash and lock-step clock) in this process."""

    def __init__(self, step_us: int = 2000) -> None:
        self._lib = _load()
        self._handle = self._lib.dk_create(step_us)
        if not self._handle:
            raise DeckBridgeError(
                "the in-process deck did not boot (its compiled-in default blob is invalid)"
            )
        self._out = ctypes.create_string_buffer(OUT_CAPACITY)
        self._uart, self._usb = self._lib.dk_uart, self._lib.dk_usb

    def uart(self, data: bytes) -> bytes:
        """Bytes to the deck's UART; returns what the deck wrote back on it (a reply per request)."""
        n = self._uart(self._handle, data, len(data), self._out, OUT_CAPACITY)
        return self._out.raw[:n] if n > 0 else b""

    def usb(self, data: bytes) -> bytes:
        n = self._usb(self._handle, data, len(data), self._out, OUT_CAPACITY)
        return self._out.raw[:n] if n > 0 else b""

    def close(self) -> None:
        if self._handle:
            self._lib.dk_destroy(self._handle)
            self._handle = None


class InprocUsb:
    """The deck's USB serial line with pyserial's ``write``/``read`` (for ``DeckClient``)."""

    def __init__(self, deck: InprocDeck) -> None:
        self._deck = deck
        self._rx = bytearray()

    def write(self, data: bytes) -> int:
        self._rx += self._deck.usb(bytes(data))
        return len(data)

    @property
    def in_waiting(self) -> int:
        return len(self._rx)

    def read(self, n: int = 1) -> bytes:
        data = bytes(self._rx[:n])
        del self._rx[:n]
        return data

    def close(self) -> None:
        pass


class InprocDeckPort:
    """``SnnPatch``'s UART to an ``InprocDeck`` (lock step; see the module docstring)."""

    def __init__(self, deck: InprocDeck, timing: WireTiming | None = None, seed: int = 0) -> None:
        self.deck = deck
        self._wire = WireModel(timing or WireTiming())
        self._line = FaultyLine(seed)
        self.fault = Fault.NONE
        self._arrived: deque[tuple[float, bytes]] = deque()
        self.requests = 0
        self.replies = 0

    def send(self, frame: bytes, now_us: int) -> None:
        self.requests += 1
        t_rx = self._wire.reply_complete_us(now_us)
        reply = self.deck.uart(frame)
        if not reply:
            return
        self.replies += 1
        delivered = self._line.apply(self.fault, t_rx, reply)
        if delivered is None:
            return
        arrived = self._arrived
        if arrived and arrived[-1][0] > delivered[0]:
            items = sorted([*arrived, delivered], key=lambda pair: pair[0])
            arrived.clear()
            arrived.extend(items)
        else:
            arrived.append(delivered)

    def receive(self, now_us: int) -> list[tuple[int, bytes]]:
        out = []
        arrived = self._arrived
        while arrived and arrived[0][0] <= now_us:
            t, data = arrived.popleft()
            out.append((int(t), data))
        return out

    def close(self) -> None:
        self.deck.close()
