"""One small event type for every long task: training, flashing, uploads, flight tests.

A task calls its callback with ``ProgressEvent``s: one ``started``, any number of ``progress``, then
exactly one of ``finished``, ``failed`` or ``cancelled``. ``fraction`` is the part done in [0, 1] (None
when unknown); ``data`` carries the task's own figures (for training: epoch, step, losses, eta_s).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

KINDS = ("started", "progress", "finished", "failed", "cancelled")


@dataclass(frozen=True)
class ProgressEvent:
    kind: str
    task: str
    fraction: float | None = None
    message: str = ""
    data: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown progress event kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        if self.fraction is not None and not 0.0 <= self.fraction <= 1.0:
            raise ValueError(f"progress fraction must be in [0, 1], got {self.fraction}")

    @property
    def done(self) -> bool:
        return self.kind in ("finished", "failed", "cancelled")


ProgressCallback = Callable[[ProgressEvent], None]


def ignore_progress(event: ProgressEvent) -> None:
    """A callback that drops every event."""


def eta_seconds(started_at: float, fraction: float, now: float | None = None) -> float | None:
    """Remaining time assuming constant speed: elapsed·(1 − f)/f; None before any progress."""
    if fraction <= 0.0:
        return None
    elapsed = (time.monotonic() if now is None else now) - started_at
    return elapsed * (1.0 - fraction) / fraction


def format_duration(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"
