"""neurocf_common.protocols.appstream against the C encoder (cf_firmware_patch/src/snn_stream.h), byte for
byte: a tiny C program built from the one header encodes, Python decodes and re-encodes."""

from __future__ import annotations

import random
import struct
import subprocess
from pathlib import Path

import pytest

from neurocf_common.protocols import appstream

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def c_encoder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    exe = tmp_path_factory.mktemp("stream") / "stream_vectors"
    cmd = [
        "gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2",
        "-I", str(REPO / "cf_firmware_patch/src"), "-I", str(REPO / "deck_firmware/protocol"),
        str(REPO / "cf_firmware_patch/host/stream_vectors.c"), "-o", str(exe),
    ]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return exe


def random_rate(rng: random.Random) -> float:
    kind = rng.random()
    if kind < 0.1:
        return rng.choice([0.05, -0.05, 0.15, -0.25, 12.35, -7.45])  # ties after the x10 scaling
    if kind < 0.15:
        return rng.choice([5000.0, -5000.0, 3276.7, -3276.8, float("inf"), float("-inf"), float("nan")])
    return rng.uniform(-900.0, 900.0)


def run_c(exe: Path, rows: list[tuple]) -> tuple[list[bytes], int]:
    text = "".join(" ".join(str(v) for v in row) + "\n" for row in rows)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.split(
        "\n"
    )
    packets = [bytes.fromhex(line) for line in out if line and not line.startswith("discarded")]
    discarded = int(next(line for line in out if line.startswith("discarded")).split()[1])
    return packets, discarded


def test_python_matches_c_byte_for_byte(c_encoder: Path) -> None:
    rng = random.Random(20230403)
    rows = []
    for i in range(400):
        index = (65530 + i) & 0xFFFF  # crosses the 16-bit wrap
        rates = [random_rate(rng) for _ in range(6)]
        rows.append((index, rng.randint(0, 1), rng.randint(0, 7), *[repr(float(r)) for r in rates]))
    packets, discarded = run_c(c_encoder, rows)
    assert discarded == 0 and len(packets) == 200
    for k, packet in enumerate(packets):
        assert len(packet) == appstream.PACKET_LEN <= 30
        pair = rows[2 * k : 2 * k + 2]
        samples = [
            appstream.make_sample(
                r[0], [float(v) for v in r[3:6]], [float(v) for v in r[6:9]], bool(r[1]), r[2]
            )
            for r in pair
        ]
        assert appstream.encode_packet(pair[0][0], samples) == packet, f"packet {k}"
        decoded = appstream.decode_packet(packet)
        assert [(s.index, s.armed, s.snn_axes, s.setpoint_raw, s.measured_raw) for s in decoded] == [
            (s.index, s.armed, s.snn_axes, s.setpoint_raw, s.measured_raw) for s in samples
        ]


def test_quantisation_edges() -> None:
    assert appstream.rate_to_wire(0.05) == 0  # 0.5 rounds to even
    assert appstream.rate_to_wire(0.15) == 2  # float32(0.15) * 10 = 1.5 -> 2
    assert appstream.rate_to_wire(float("nan")) == 0
    assert appstream.rate_to_wire(1e9) == 32767 and appstream.rate_to_wire(-1e9) == -32768


def test_a_break_in_the_sequence_starts_a_new_packet(c_encoder: Path) -> None:
    rows = [(i, 1, 0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0) for i in (10, 11, 12, 20, 21)]
    packets, discarded = run_c(c_encoder, rows)
    assert discarded == 1  # sample 12 had no partner
    assert [appstream.decode_packet(p)[0].index for p in packets] == [10, 20]
    receiver = appstream.StreamReceiver()
    got = [s.index for p in packets for s in receiver.feed(p)]
    assert got == [10, 11, 20, 21] and receiver.lost_samples == 8


def test_receiver_unwraps_counts_losses_and_survives_bad_packets() -> None:
    def packet(first: int) -> bytes:
        s = appstream.make_sample(first, [0, 0, 0], [0, 0, 0], True, 0)
        return appstream.encode_packet(first, [s, s])

    receiver = appstream.StreamReceiver()
    indices = []
    for first in (65532, 65534, 0, 4):  # wraps; 2 and 3 lost
        indices += [s.index for s in receiver.feed(packet(first))]
    assert indices == [65532, 65533, 65534, 65535, 65536, 65537, 65540, 65541]
    assert receiver.lost_samples == 2 and receiver.samples_received == 8
    assert receiver.feed(b"\x55" * 29) == [] and receiver.feed(b"") == []
    assert receiver.feed(packet(0)) == []  # an old packet is not accepted as news
    assert receiver.bad_packets == 3


def test_decode_errors_say_what_is_wrong() -> None:
    good = appstream.encode_packet(0, [appstream.make_sample(0, [0, 0, 0], [0, 0, 0], False, 0)] * 2)
    with pytest.raises(appstream.AppStreamError, match="28 bytes, expected 29"):
        appstream.decode_packet(good[:-1])
    with pytest.raises(appstream.AppStreamError, match="version 2"):
        appstream.decode_packet(struct.pack("<B", 0x22) + good[1:])
