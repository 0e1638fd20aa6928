"""deck_sim, the simulated deck, driven as the simulator and the ground station drive it: UART frames on
one pty, the USB protocol (through ``neurocf_common.protocols.usb_client``) on the other, flash in a file."""

from __future__ import annotations

import time

import numpy as np
import pytest
import serial
from deck_test_helpers import DECK_DIR, run_replay

from crazyflie_sim.deck.sim_process import DeckSim
from neurocf_common.protocols import uart, usb
from neurocf_common.protocols.usb_client import DeckClient, DeckError

DEFAULT_BLOB = DECK_DIR.parent / "models" / "default" / "weights.snnw"  # what deck_sim compiles in


def exchange(port: serial.Serial, parser: uart.FrameParser, req: uart.Request, timeout_s=1.0) -> uart.Reply:
    port.write(uart.encode_request(req))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for frame in parser.feed(port.read(max(1, port.in_waiting))):
            reply = uart.decode_reply(frame)
            if reply.seq == req.seq:
                return reply
    raise AssertionError(f"no reply to seq {req.seq}")


@pytest.fixture
def sim(deck_host, tmp_path):
    with DeckSim.start(tmp_path / "flash.bin", lockstep_us=2000) as s:
        yield s


def test_replies_equal_core_replay_and_usb_identify(sim, deck_host, tmp_path):
    rng = np.random.default_rng(3)
    n = 300
    sp = rng.integers(-2000, 2000, (n, 3))
    m = rng.integers(-2000, 2000, (n, 3))
    armed = np.ones(n, bool)
    armed[100:110] = False
    port = serial.Serial(sim.uart, timeout=0.05)
    parser = uart.FrameParser(uart.TYPE_REPLY)
    replies = [
        exchange(port, parser, uart.Request(k & 0xFF, int(armed[k]), tuple(sp[k]), tuple(m[k])))
        for k in range(n)
    ]
    port.close()
    lines = [
        f"{int(not a)} " + " ".join(str(v) for v in (*s, *mm)) for s, mm, a in zip(sp, m, armed, strict=True)
    ]
    # The simulated deck runs the compiled-in default, the project's default model.
    want = run_replay(deck_host / "deck_replay", DEFAULT_BLOB, lines, tmp_path, "--wire")
    assert [list(r.terms) for r in replies] == [[int(v) for v in f[:9]] for f in want]
    assert all(r.status & uart.STATUS_DEFAULT_WTS and r.status & uart.STATUS_RUNNING for r in replies)
    assert [bool(r.status & uart.STATUS_RESET) for r in replies] == list(~armed)
    with DeckClient.open(sim.usb) as deck:
        ident = deck.identify()
        assert (
            ident.n_units == (80, 80, 160) and ident.active_slot == usb.SLOT_DEFAULT and ident.default_weights
        )
        stats = deck.stats()
        assert stats.frames_good == n and stats.steps == n and stats.frames_bad == 0
        assert stats.resets == 1 and stats.rng_step == n
        assert 0 < stats.loop_min_ns <= stats.loop_mean_ns <= stats.loop_max_ns


def test_upload_readback_reboot_and_rejection(sim, authors_blob_path, test_blob_path):
    blob = authors_blob_path.read_bytes()
    with DeckClient.open(sim.usb) as deck:
        progress = []
        result = deck.upload(blob, chunk_size=700, progress=lambda done, total: progress.append(done))
        assert (result.slot, result.generation) == (0, 1) and progress[-1] == len(blob)
        ident = deck.identify()
        assert (ident.active_slot, ident.rng_kind, ident.axis_mask, ident.blob_size) == (
            0,
            0,
            0b011,
            len(blob),
        )
        assert deck.read_blob() == blob
        assert deck.read_blob(usb.SLOT_DEFAULT) == DEFAULT_BLOB.read_bytes()
        # A blob of another shape: rejected by name, the uploaded weights stay.
        wrong = bytearray(test_blob_path.read_bytes())
        wrong[22:26] = (78).to_bytes(2, "little") + (82).to_bytes(2, "little")
        wrong[-4:] = __import__("zlib").crc32(bytes(wrong[:-4])).to_bytes(4, "little")
        with pytest.raises(DeckError, match="wrong shape"):
            deck.upload(bytes(wrong))
        assert deck.identify().active_slot == 0
        # Reboot into the bootloader: the simulated deck boots again from its flash file.
        deck.reboot_to_bootloader()
        assert any(e.get("event") == "reboot" for e in sim.events(timeout_s=2.0))
        ident = deck.identify()
        assert (ident.active_slot, ident.generation, ident.blob_crc) == (0, 1, result.blob_crc)


def test_flight_log_download_and_modes(sim):
    port = serial.Serial(sim.uart, timeout=0.05)
    parser = uart.FrameParser(uart.TYPE_REPLY)
    with DeckClient.open(sim.usb) as deck:
        assert deck.log_start(decimation=1) == 15360
        for k in range(40):
            exchange(port, parser, uart.Request(k, 1, (k, 2 * k, -k), (1, 2, 3)))
        deck.set_mode(usb.MODE_BYPASS)
        bypass = exchange(port, parser, uart.Request(40, 1, (5, 5, 5), (1, 2, 3)))
        assert bypass.status & uart.STATUS_BYPASS and bypass.terms == (0,) * 9
        deck.log_stop()
        records = deck.log_download()
        assert len(records) == 41
        assert list(records["seq"]) == list(range(41))
        assert list(records["setpoint"][7]) == [7, 14, -7]
        assert np.all(np.diff(records["t_us"].astype(np.int64)) == 2000)  # lock-step clock
        assert records["spikes"].sum() > 0
    port.close()


def test_link_timeout_in_real_time(deck_host, tmp_path):
    with DeckSim.start(tmp_path / "flash.bin", link_timeout_ms=30) as s:
        port = serial.Serial(s.uart, timeout=0.05)
        parser = uart.FrameParser(uart.TYPE_REPLY)
        for k in range(5):
            exchange(port, parser, uart.Request(k, 1, (100, 0, 0), (0, 0, 0)))
        time.sleep(0.15)
        after = exchange(port, parser, uart.Request(9, 1, (100, 0, 0), (0, 0, 0)))
        assert after.status & uart.STATUS_RESET
        with DeckClient.open(s.usb) as deck:
            assert deck.stats().timeouts == 1
        port.close()


def test_usb_garbage_then_commands_still_work(sim):
    with serial.Serial(sim.usb, timeout=0.05) as raw:
        # Garbage, including a frame start whose length field promises 1000 bytes that never come.
        raw.write(bytes(range(256)) + bytes([0xD5, 0x7E, 1, 1, 0, 0xE8, 0x03]) + b"\x00" * 10)
    time.sleep(0.05)
    with DeckClient.open(sim.usb) as deck:
        assert deck.identify().usb_version == usb.VERSION
        assert deck.stats().usb_frames_good >= 1


class DropFirstCommitAnswer:
    """A serial port that loses the deck's first answer to UPLOAD_COMMIT (a flaky USB link)."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port
        self.dropped = False
        self.parser = usb.FrameParser(want_response=True)
        self.held = b""

    @property
    def in_waiting(self) -> int:
        return self.port.in_waiting

    def write(self, data: bytes) -> None:
        self.port.write(data)

    def read(self, n: int) -> bytes:
        data = self.port.read(n)
        if self.dropped or not data:
            return data
        frames = self.parser.feed(data)
        if any(f.command == usb.CMD_UPLOAD_COMMIT | usb.RESPONSE for f in frames):
            self.dropped = True
            return b""
        return data

    def close(self) -> None:
        self.port.close()


def test_upload_survives_a_lost_commit_answer(sim, authors_blob_path):
    blob = authors_blob_path.read_bytes()
    port = DropFirstCommitAnswer(serial.Serial(sim.usb, timeout=0.02))
    deck = DeckClient(port, name=sim.usb, timeout_s=0.3)
    result = deck.upload(blob)
    assert port.dropped
    assert (result.slot, result.generation) == (0, 1)
    assert deck.identify().blob_size == len(blob)
    deck.close()
