"""A recording session on an open link: presets, link-loss handling and the dataset's end record.

Presets:

- ``training``: the firmware patch's 500 Hz app-channel stream (``stream.py``), switched on with the
  patch's parameter ``snn_ctl.stream`` = 1 at start and off at the end. A Crazyflie without the patch
  has no such parameter and is refused before anything is written. Source ``appchannel``, 500 Hz,
  synchronous: training-grade.
- ``monitoring``: the log blocks of a telemetry preset (``groundstation/presets/logs/``, ``rates`` by
  default), merged sample-and-hold by ``LogSession``; ``timestamp_us = firmware ms · 1000``. A step of
  more than 1.5 periods between consecutive rows is recorded as a gap of ``round(Δt / P) − 1`` missing
  rows. Source ``logblocks``, not synchronous: not training-grade.

Durability is the dataset writer's (a fsynced chunk at least every 0.5 s, docs/dataset-format.md), so a
process killed at any instant leaves everything but the last chunk, readable with
``groundstation dataset repair``. A link that dies is noticed through cflib's ``connection_lost`` /
``disconnected`` callbacks; the recorder then writes every row it received, and closes the dataset with
``"ended": {"reason": "link lost", ...}`` in the manifest. Other end reasons: ``duration``,
``stopped`` (the user), ``error``.
"""

from __future__ import annotations

import datetime as dt
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from groundstation.crazyflie.events import EventBus
from groundstation.crazyflie.params import has_param, set_param
from groundstation.record.stream import RATE_HZ, StreamToDataset, stream_channels
from groundstation.telemetry.log_config import load_preset, resolve
from groundstation.telemetry.session import LogSession, MergedSample
from groundstation.telemetry.toc import toc_from_crazyflie
from neurocf_common.errors import UserFacingError
from training.data.dataset import TIME_CHANNEL, DatasetWriter
from training.data.importer import unit_of

PRESETS = ("monitoring", "training")
STREAM_PARAM = "snn_ctl.stream"
LINK_LOST = "link lost"


@dataclass(frozen=True)
class RecordingStatus:
    samples: int
    lost_samples: int
    gaps: int
    bad_packets: int
    link_lost: str | None  # cflib's message once the link died
    errors: tuple[str, ...] = ()  # log blocks the Crazyflie refused (monitoring)


def _now_iso() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class Recorder:
    """``start()``, then ``pump()`` from one thread (it writes what arrived), then ``stop(reason)``."""

    def __init__(self, link, out_dir: Path, preset: str, log_config: str = "rates") -> None:
        if preset not in PRESETS:
            raise UserFacingError(f"recording preset {preset!r}: expected one of {', '.join(PRESETS)}")
        self.link, self.out_dir, self.preset, self.log_config = link, Path(out_dir), preset, log_config
        self.writer: DatasetWriter | None = None
        self.samples = 0
        self._stream: StreamToDataset | None = None
        self._packets: queue.Queue = queue.Queue()
        self._session: LogSession | None = None
        self._period_ms = 0
        self._last_ms: int | None = None
        self._lost_rows = 0
        self._lost = threading.Event()
        self._lost_message = ""
        self._callbacks: list[tuple[object, object]] = []

    # ----------------------------------------------------------------------------------------- start

    def start(self) -> None:
        cf = self.link.cf
        if self.preset == "training" and not has_param(cf, STREAM_PARAM):
            raise UserFacingError(
                f"{self.link.uri}: this Crazyflie's firmware has no parameter {STREAM_PARAM}, so it lacks "
                "the SNN firmware patch (cf_firmware_patch/) and sends no 500 Hz stream; flash the patched "
                "firmware (groundstation cf flash) or record --preset monitoring"
            )
        resolved = None
        if self.preset == "monitoring":
            resolved = resolve(load_preset(self.log_config), toc_from_crazyflie(cf))
        self._watch_link(cf)
        if self.preset == "training":
            self.writer = self._open_writer("appchannel", stream_channels(), RATE_HZ, True)
            self._stream = StreamToDataset.new(self.writer)
            self._subscribe(cf.appchannel.packet_received, self._packets.put)
            set_param(cf, STREAM_PARAM, 1)
            return
        names = [name for block in resolved.blocks for name, _ in block.variables]
        channels = [{"name": TIME_CHANNEL, "dtype": "int64", "unit": "us"}]
        channels += [{"name": n, "dtype": "float32", "unit": unit_of(n)} for n in names]
        self._period_ms = resolved.spec.period_ms
        self.writer = self._open_writer("logblocks", channels, 1000.0 / self._period_ms, False)
        self._session = LogSession(cf, resolved, EventBus())
        self._session.start()

    def _open_writer(
        self, kind: str, channels: list[dict], rate_hz: float, synchronous: bool
    ) -> DatasetWriter:
        what = (
            "500 Hz app-channel stream" if kind == "appchannel" else f"log blocks of preset {self.log_config}"
        )
        fields = {
            "name": self.out_dir.name,
            "source_kind": kind,
            "channels": channels,
            "rate_hz": rate_hz,
            "synchronous": synchronous,
            "notes": f"recorded by groundstation record from {self.link.uri}: {self.preset} preset, {what}",
        }
        return DatasetWriter(self.out_dir, fields)

    def _subscribe(self, caller, callback) -> None:
        caller.add_callback(callback)
        self._callbacks.append((caller, callback))

    def _watch_link(self, cf) -> None:
        def lost(_uri, message="") -> None:
            self._lost_message = self._lost_message or str(message) or "disconnected"
            self._lost.set()

        self._subscribe(cf.connection_lost, lost)
        self._subscribe(cf.disconnected, lost)

    # ------------------------------------------------------------------------------------------ pump

    @property
    def link_lost(self) -> bool:
        return self._lost.is_set()

    def pump(self) -> RecordingStatus:
        writer = self._require_writer()
        if self._stream is not None:
            while True:
                try:
                    payload = self._packets.get_nowait()
                except queue.Empty:
                    break
                self.samples += self._stream.feed(bytes(payload))
        else:
            self._append_merged(writer, self._session.pump())
        writer.poll()
        return self.status()

    def status(self) -> RecordingStatus:
        writer = self._require_writer()
        if self._stream is not None:
            lost, bad = self._stream.receiver.lost_samples, self._stream.receiver.bad_packets
        else:
            lost, bad = self._lost_rows, 0
        errors = tuple(self._session.errors) if self._session is not None else ()
        return RecordingStatus(self.samples, lost, len(writer.gaps), bad, self._lost_message or None, errors)

    def _append_merged(self, writer: DatasetWriter, samples: list[MergedSample]) -> None:
        """Rows of merged log samples; a time step over 1.5 periods becomes a gap (module docstring)."""
        start = 0
        for k, sample in enumerate(samples):
            previous = self._last_ms
            self._last_ms = sample.time_ms
            if previous is None or sample.time_ms - previous <= 1.5 * self._period_ms:
                continue
            self._write_rows(writer, samples[start:k])
            start = k
            missing = round((sample.time_ms - previous) / self._period_ms) - 1
            self._lost_rows += missing
            writer.mark_gap("log block packets lost", missing, previous * 1000, sample.time_ms * 1000)
        self._write_rows(writer, samples[start:])

    def _write_rows(self, writer: DatasetWriter, samples: list[MergedSample]) -> None:
        if not samples:
            return
        columns = {TIME_CHANNEL: np.array([s.time_ms * 1000 for s in samples], dtype=np.int64)}
        for channel in writer.channels:
            if channel.name != TIME_CHANNEL:
                columns[channel.name] = np.array([s.values[channel.name] for s in samples], dtype=np.float32)
        writer.append(columns)
        self.samples += len(samples)

    def _require_writer(self) -> DatasetWriter:
        if self.writer is None:
            raise UserFacingError("the recorder was not started")
        return self.writer

    # ------------------------------------------------------------------------------------------ stop

    def stop(self, reason: str = "stopped") -> Path:
        """Write what arrived, switch the stream off (if the link still lives) and close the dataset."""
        writer = self.writer
        cf = self.link.cf
        if self.link_lost:
            reason = LINK_LOST
        try:
            if writer is not None and writer.failed is None:  # after a failed write nothing more is written
                self.pump()
            if self._session is not None and not self.link_lost:
                self._session.stop()
            if self._stream is not None and not self.link_lost:
                try:
                    set_param(cf, STREAM_PARAM, 0)
                except UserFacingError:
                    pass  # the link went quiet while we stopped: the Crazyflie stops streaming at reboot
        finally:
            for caller, callback in self._callbacks:
                caller.remove_callback(callback)
            self._callbacks.clear()
            if writer is not None:
                ended = {"reason": reason, "at": _now_iso()}
                if reason == LINK_LOST:
                    ended["message"] = self._lost_message
                writer.manifest["ended"] = ended
                writer.close()
        return self.out_dir


def record_until(
    recorder: Recorder,
    duration_s: float | None,
    on_status=None,
    stop: threading.Event | None = None,
    poll_s: float = 0.02,
    status_every_s: float = 1.0,
) -> str:
    """Pump ``recorder`` until ``duration_s`` passed, ``stop`` is set or the link died; returns why
    (``duration``, ``stopped`` or ``link lost``). The caller then calls ``recorder.stop(reason)``."""
    stop = stop or threading.Event()
    began = last_status = time.monotonic()
    while True:
        status = recorder.pump()
        now = time.monotonic()
        if on_status is not None and now - last_status >= status_every_s:
            on_status(status, now - began)
            last_status = now
        if recorder.link_lost:
            return LINK_LOST
        if duration_s is not None and now - began >= duration_s:
            return "duration"
        if stop.wait(poll_s):
            return "stopped"
