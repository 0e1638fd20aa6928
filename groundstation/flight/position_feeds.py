"""Where a flight's positions come from (a sequence's ``position_source``, columns ``x, y, z``).

- ``onboard``: the state estimate (``stateEstimate.*``), no feed;
- ``mocap``: a motion-capture system through the optional ``motioncapture`` library; each frame's rigid
  body is sent as ``extpose`` (``extpos`` when it has no orientation), as cflib's examples do;
- ``csv``: a replay file (``time_s,x,y,z``) sent as ``extpos`` at its times;
- ``sim``: a simulator's ground truth (``sim://`` URIs, through the ``SimulatorAccess`` its registrar
  passed in).
"""

from __future__ import annotations

import csv
import math
import threading
from pathlib import Path

from groundstation.crazyflie.link import Link
from groundstation.crazyflie.simulator_access import NO_SIMULATOR, SimulatorAccess
from groundstation.flight.sequence import Sequence
from neurocf_common.errors import UserFacingError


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


def position_feed(link: Link, sequence: Sequence, options, clock, simulator: SimulatorAccess | None = None):
    """The feed of positions the sequence's ``position_source`` needs, and what closes it (or None)."""
    source = sequence.position_source
    if source == "onboard":
        return None, None
    if source == "sim":
        if simulator is None:
            raise UserFacingError(f"position source sim: {NO_SIMULATOR}")
        if not link.uri.startswith("sim://"):
            raise UserFacingError(f"position source sim needs a sim:// URI, not {link.uri}")
        return simulator.truth_position(link.uri), None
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
