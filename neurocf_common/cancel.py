"""A cancel token: how one thread asks a long task running in another to stop, and says why.

A task (training, a flight, an upload, a recording) takes a ``CancelToken`` and polls ``cancelled`` (or
calls ``raise_if_cancelled``) at its safe points; whoever wants it stopped (the CLI's signal handler, the
TUI's abort key, a test) calls ``cancel(reason)``. The first reason wins, so "SIGTERM" is not overwritten
by a later "operator abort". The token is a value passed in, never a global: each task has its own.
"""

from __future__ import annotations

import threading


class Cancelled(Exception):
    """Raised by ``CancelToken.raise_if_cancelled`` inside a task that was asked to stop."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class CancelToken:
    """Set once, read from any thread; ``wait`` sleeps until cancelled or the timeout passes."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._lock = threading.Lock()
        self._reason = ""

    def cancel(self, reason: str = "cancelled") -> None:
        with self._lock:
            if not self._event.is_set():
                self._reason = reason
                self._event.set()

    @property
    def cancelled(self) -> bool:
        return self._event.is_set()

    @property
    def reason(self) -> str:
        return self._reason

    def wait(self, timeout_s: float | None = None) -> bool:
        """True when cancelled within ``timeout_s``."""
        return self._event.wait(timeout_s)

    def raise_if_cancelled(self) -> None:
        if self._event.is_set():
            raise Cancelled(self._reason)

    def __call__(self) -> bool:
        """The token as a ``should_stop`` callable."""
        return self._event.is_set()
