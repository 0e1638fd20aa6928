"""SIGINT, SIGTERM and SIGHUP as a cancel: the one way ``fly``, ``record`` and ``train`` are stopped.

Inside ``cancel_on_signals(token)`` the first of these signals calls ``token.cancel(NAME)`` (``"SIGTERM"``,
...) and prints ``message``; the task polls the token at its safe points (a flight lands and writes what
was flown, a recording closes its dataset, training keeps the best model so far). A further signal
cancels ``again`` when given (``fly``: cut the motors, the operator's second request) and is otherwise
ignored. The previous handlers come back on exit. Off the main thread (where Python cannot install a
handler) the block runs without them.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from neurocf_common.cancel import CancelToken

SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextmanager
def cancel_on_signals(
    token: CancelToken,
    message: str = "",
    again: CancelToken | None = None,
    again_message: str = "",
) -> Iterator[CancelToken]:
    if threading.current_thread() is not threading.main_thread():
        yield token
        return

    def handle(signum: int, _frame) -> None:  # never raises: the task decides when to stop
        name = signal.Signals(signum).name
        if not token.cancelled:
            token.cancel(name)
            if message:
                print(f"{name}: {message}", file=sys.stderr, flush=True)
        elif again is not None and not again.cancelled:
            again.cancel(f"{name} again")
            if again_message:
                print(f"{name} again: {again_message}", file=sys.stderr, flush=True)

    previous = {signum: signal.signal(signum, handle) for signum in SIGNALS}
    try:
        yield token
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
