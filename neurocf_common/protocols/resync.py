"""Resynchronisation shared by the streaming frame parsers (``uart.FrameParser``, ``usb.FrameParser``).

After a rejected frame both parsers drop its first byte and everything up to the next sync byte, then
parse again from there: a frame that starts inside the rejected bytes is still found, and every byte is
counted once, as dropped or as part of a frame (the firmware's C parsers count the same way)."""

from __future__ import annotations


def drop_to_next_sync(buf: bytearray, sync: int) -> int:
    """Delete ``buf[0]`` and the bytes before the next ``sync`` (or all of them); returns how many went."""
    start = 1
    while start < len(buf) and buf[start] != sync:
        start += 1
    del buf[:start]
    return start
