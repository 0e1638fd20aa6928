"""The firmware's console text (the CRTP console port, what the Crazyflie prints with DEBUG_PRINT)."""

from __future__ import annotations

from collections.abc import Callable


def follow_console(link, on_text: Callable[[str], None]) -> None:
    """Call ``on_text`` with each piece of console text as it arrives (on cflib's thread), for as long as
    ``link`` is open."""
    link.cf.console.receivedChar.add_callback(on_text)
