"""The Python mirrors (``neurocf_common.protocols.uart`` / ``usb``) against the C headers: the same bytes
in give the same frames and the same counters out (the C side through ``deck_parse``), on random
streams of valid, mutated and garbage frames; plus encoder vectors and the rounding helpers."""

from __future__ import annotations

import json
import random
import struct
import subprocess
import zlib

import numpy as np
import pytest

from neurocf_common.protocols import uart, usb


def c_parse(deck_host, mode: str, data: bytes, idle_at=()) -> tuple[list[bytes], dict]:
    args = [str(deck_host / "deck_parse"), mode]
    for n in idle_at:
        args += ["--idle-at", str(n)]
    out = subprocess.run(args, input=data, capture_output=True, check=True).stdout.decode().splitlines()
    return [bytes.fromhex(line) for line in out[:-1]], json.loads(out[-1])


def mutate(rng: random.Random, frame: bytes) -> bytes:
    f = bytearray(frame)
    kind = rng.randrange(5)
    if kind == 0:
        for _ in range(rng.randint(1, 3)):
            bit = rng.randrange(len(f) * 8)
            f[bit // 8] ^= 1 << (bit % 8)
    elif kind == 1:
        f = f[: rng.randrange(1, len(f))]
    elif kind == 2:
        f.insert(rng.randrange(1, len(f)), rng.randrange(256))
    elif kind == 3:
        for _ in range(rng.randint(2, 6)):
            f[rng.randrange(len(f))] = rng.randrange(256)
    else:
        f = bytearray(rng.randbytes(rng.randrange(1, 40)))
    return bytes(f)


def random_uart_frame(rng: random.Random, frame_type: int) -> bytes:
    if frame_type == uart.TYPE_REQUEST:
        vals = [rng.randint(-32768, 32767) for _ in range(6)]
        return uart.encode_request(
            uart.Request(rng.randrange(256), rng.randrange(2), tuple(vals[:3]), tuple(vals[3:]))
        )
    return uart.encode_reply(
        uart.Reply(
            rng.randrange(256), rng.randrange(256), tuple(rng.randint(-32768, 32767) for _ in range(9))
        )
    )


def random_usb_frame(rng: random.Random, response: bool) -> bytes:
    command = rng.randrange(1, 0x80) | (usb.RESPONSE if response else 0)
    return usb.encode_frame(command, rng.randrange(256), rng.randbytes(rng.randrange(0, 80)))


def stream(rng: random.Random, make, n_frames: int) -> bytes:
    parts = []
    for _ in range(n_frames):
        frame = make()
        parts.append(frame if rng.random() < 0.4 else mutate(rng, frame))
    return b"".join(parts)


@pytest.mark.parametrize("frame_type", [uart.TYPE_REQUEST, uart.TYPE_REPLY])
def test_uart_mirror_matches_c_parser(deck_host, frame_type):
    rng = random.Random(frame_type)
    data = stream(rng, lambda: random_uart_frame(rng, frame_type), 6000)
    mode = "uart-request" if frame_type == uart.TYPE_REQUEST else "uart-reply"
    c_frames, c_counts = c_parse(deck_host, mode, data)
    parser = uart.FrameParser(frame_type)
    py_frames = parser.feed(data)
    assert py_frames == c_frames
    assert len(py_frames) > 2000
    for key in ("frames_ok", "crc_errors", "header_errors", "bytes_dropped", "bytes_in_frames"):
        assert getattr(parser, key) == c_counts[key], key
    assert parser.pending == c_counts["pending"]
    assert parser.bytes_in_frames + parser.bytes_dropped + parser.pending == len(data)


@pytest.mark.parametrize("response", [False, True])
def test_usb_mirror_matches_c_parser(deck_host, response):
    rng = random.Random(10 + response)
    data = stream(rng, lambda: random_usb_frame(rng, response), 3000)
    # The line goes quiet now and then (the C side calls idle at those byte counts, Python likewise).
    idle_at = sorted(rng.sample(range(len(data)), 60))
    c_frames, c_counts = c_parse(deck_host, "usb-response" if response else "usb-request", data, idle_at)
    parser = usb.FrameParser(want_response=response)
    py_frames, last = [], 0
    for cut in idle_at:
        py_frames += parser.feed(data[last:cut])
        py_frames += parser.idle()
        last = cut
    py_frames += parser.feed(data[last:])
    as_bytes = [usb.encode_frame(f.command, f.seq, f.payload) for f in py_frames]
    assert as_bytes == c_frames
    assert len(py_frames) > 1000
    for key in ("frames_ok", "crc_errors", "header_errors", "stalls", "bytes_dropped", "bytes_in_frames"):
        assert getattr(parser, key) == c_counts[key], key
    assert parser.pending == c_counts["pending"]


def test_python_parsers_survive_random_bytes():
    rng = random.Random(5)
    for parser in (uart.FrameParser(uart.TYPE_REQUEST), uart.FrameParser(uart.TYPE_REPLY),
                   usb.FrameParser(False), usb.FrameParser(True)):  # fmt: skip
        data = rng.randbytes(200_000)
        parser.feed(data)
        if isinstance(parser, usb.FrameParser):
            parser.idle()
        assert parser.bytes_in_frames + parser.bytes_dropped + parser.pending == len(data)


def test_encoding_vectors():
    assert uart.crc16(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE check value
    frame = uart.encode_request(uart.Request(7, 1, (100, -200, 300), (-1, 0, 32767)))
    assert len(frame) == uart.REQUEST_LEN and frame[:4] == bytes([0xA5, 0x11, 7, 1])
    assert struct.unpack_from("<6h", frame, 4) == (100, -200, 300, -1, 0, 32767)
    assert uart.decode_request(frame) == uart.Request(7, 1, (100, -200, 300), (-1, 0, 32767))
    reply = uart.encode_reply(uart.Reply(9, uart.STATUS_RUNNING, tuple(range(-4, 5))))
    assert len(reply) == uart.REPLY_LEN and uart.decode_reply(reply).terms == tuple(range(-4, 5))
    usb_frame = usb.encode_frame(usb.CMD_IDENTIFY, 3)
    assert usb_frame == bytes([0xD5, 0x7E, 2, 1, 3, 0, 0]) + struct.pack(
        "<I", zlib.crc32(bytes([2, 1, 3, 0, 0]))
    )  # USB protocol version 2


def test_wire_quantisation_helpers():
    assert list(uart.sat_i16([0.5, 1.5, 2.5, -0.5, -1.5, 32767.4, 40000, -40000, np.nan])) == [
        0, 2, 2, 0, -2, 32767, 32767, -32768, 0,
    ]  # fmt: skip
    assert list(uart.rate_to_wire([12.34, -0.05, 1e6])) == [123, 0, 32767]  # 12.34 * 10 in f32 is 123.4
    assert uart.rate_from_wire([123])[0] == np.float32(123) / np.float32(10)
