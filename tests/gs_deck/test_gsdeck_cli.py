"""The deck CLI against deck_sim over its USB pty: status, upload with read-back, shape refusal, modes,
stats, the flight log (download, .decklog, CSV), reboot; and port discovery by VID:PID."""

from __future__ import annotations

import csv
import json
import time

import numpy as np
import pytest
import serial

from groundstation.cli import main
from groundstation.deck import decklog
from groundstation.deck.ports import SerialPortInfo, choose_deck_port
from groundstation.deck.upload import upload_verified
from groundstation.deck.weights import deck_weights
from neurocf_common.errors import UserFacingError
from neurocf_common.protocols import uart, usb
from neurocf_common.protocols.usb_client import DeckClient, DeckError


def drive_uart(sim, n: int, seed: int = 1) -> list[uart.Reply]:
    """n request frames on the deck's UART, as the Crazyflie sends them; returns the replies."""
    rng = np.random.default_rng(seed)
    port = serial.Serial(sim.uart, timeout=0.05)
    parser = uart.FrameParser(uart.TYPE_REPLY)
    replies = []
    try:
        for k in range(n):
            req = uart.Request(
                k & 0xFF, 1, tuple(rng.integers(-900, 900, 3)), tuple(rng.integers(-900, 900, 3))
            )
            port.write(uart.encode_request(req))
            deadline = time.monotonic() + 1.0
            got = None
            while got is None and time.monotonic() < deadline:
                for frame in parser.feed(port.read(max(1, port.in_waiting))):
                    reply = uart.decode_reply(frame)
                    if reply.seq == req.seq:
                        got = reply
            assert got is not None, f"no reply to request {k}"
            replies.append(got)
    finally:
        port.close()
    return replies


def test_status_upload_readback_and_mode(sim, default_weights, capsys):
    assert main(["deck", "status", "--port", sim.usb, "--json"]) == 0
    before = json.loads(capsys.readouterr().out)
    assert before["identity"]["active_slot"] == usb.SLOT_DEFAULT
    assert before["identity"]["weights_source"] == usb.WEIGHTS_NONE_STORED
    assert before["identity"]["blob_crc"] == int.from_bytes(
        default_weights.blob[-4:], "little"
    )  # compiled in
    assert main(["deck", "status", "--port", sim.usb]) == 0
    text = capsys.readouterr().out
    assert "compiled shape P, I, D = (80, 80, 160)" in text and "weights default (compiled in)" in text
    assert "runs built-in weights: none stored (never uploaded, or wiped when the deck firmware" in text
    assert main(["deck", "upload", "models/default", "--port", sim.usb]) == 0
    out = capsys.readouterr()
    assert "read back and verified" in out.out and "100.0 %" in out.err
    with DeckClient.open(sim.usb) as deck:
        ident = deck.identify()
        assert ident.active_slot == usb.SLOT_STORED and ident.generation == 1
        assert ident.weights_source == usb.WEIGHTS_UPLOADED
        assert ident.blob_crc == int.from_bytes(default_weights.blob[-4:], "little")
        assert deck.read_blob(usb.SLOT_ACTIVE) == default_weights.blob
    assert main(["deck", "status", "--port", sim.usb]) == 0
    assert "runs uploaded weights (stored on the deck)" in capsys.readouterr().out
    assert main(["deck", "mode", "bypass", "--port", sim.usb]) == 0
    assert "deck mode: bypass" in capsys.readouterr().out
    replies = drive_uart(sim, 5)
    assert all(r.status & uart.STATUS_BYPASS and r.terms == (0,) * 9 for r in replies)
    assert main(["deck", "stats", "--port", sim.usb, "--json", "--reset"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["frames_good"] == 5 and stats["steps"] == 5
    with DeckClient.open(sim.usb) as deck:
        assert deck.stats().frames_good == 0  # --reset zeroed them


def test_wrong_shape_is_refused_with_the_reason_and_the_weights_stay(sim, small_blob_path, capsys):
    assert main(["deck", "upload", str(small_blob_path), "--port", sim.usb]) == 2
    err = capsys.readouterr().err
    assert "(40, 40, 80)" in err and "(80, 80, 160)" in err and "wrong shape" in err
    weights = deck_weights(str(small_blob_path))
    with DeckClient.open(sim.usb) as deck:
        # sent anyway, the deck itself rejects it by name and keeps its default
        with pytest.raises(DeckError, match="wrong shape; the previous weights stay active"):
            upload_verified(deck, weights, check_shape=False)
        ident = deck.identify()
        assert ident.active_slot == usb.SLOT_DEFAULT and ident.default_weights


def test_pid_model_is_not_uploaded(sim, capsys):
    assert main(["deck", "upload", "pid", "--port", sim.usb]) == 2
    assert "not a spiking network" in capsys.readouterr().err


def test_flight_log_download_decklog_and_csv(sim, tmp_path, capsys):
    assert main(["deck", "log-start", "--port", sim.usb]) == 0
    replies = drive_uart(sim, 40, seed=5)
    assert main(["deck", "log-stop", "--port", sim.usb]) == 0
    out, csv_path = tmp_path / "flight.decklog", tmp_path / "flight.csv"
    assert main(["deck", "download-log", "--port", sim.usb, "--out", str(out), "--csv", str(csv_path)]) == 0
    log = decklog.read_decklog(out)
    assert len(log.records) == 40 and log.first_index == 0 and log.lost == 0
    assert list(log.records["seq"]) == [r.seq for r in replies]
    assert np.all(np.diff(log.time_us()) == 2000)  # lockstep: one 2 ms period per request
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) == 40 and float(rows[3]["setpoint_roll_dps"]) == log.records["setpoint"][3][0] / 10
    again = tmp_path / "again.csv"
    assert main(["deck", "log-csv", str(out), "--out", str(again)]) == 0
    assert again.read_text() == csv_path.read_text()
    out.write_bytes(out.read_bytes()[:-5])
    with pytest.raises(UserFacingError, match="truncated deck log"):
        decklog.read_decklog(out)


def test_reboot_to_bootloader_reports_the_reboot(sim, capsys):
    assert main(["deck", "reboot-bootloader", "--port", sim.usb]) == 0
    assert "rebooting" in capsys.readouterr().out
    assert {"event": "reboot", "reason": "bootloader"} in sim.events(timeout_s=2.0)


def test_port_choice_by_vid_pid():
    teensy = SerialPortInfo("/dev/ttyACM3", 0x16C0, 0x0483, "USB Serial")
    other = SerialPortInfo("/dev/ttyUSB0", 0x0403, 0x6001, "FT232R")
    assert choose_deck_port(None, [other, teensy]) == "/dev/ttyACM3"
    assert choose_deck_port("/dev/pts/9", [other]) == "/dev/pts/9"
    with pytest.raises(UserFacingError, match="no SNN deck found"):
        choose_deck_port(None, [other])
    with pytest.raises(UserFacingError, match="several Teensy"):
        choose_deck_port(None, [teensy, SerialPortInfo("/dev/ttyACM4", 0x16C0, 0x0483)])
