"""An upload cut between chunks never changes the active weights: kill deck_sim, close the port, or
drop the link and come back; then restart deck_sim on the same flash file and the old blob CRC is
what IDENTIFY reports. A later complete upload still works."""

from __future__ import annotations

import os
import signal

import pytest

from crazyflie_sim.deck.sim_process import DeckSim
from groundstation.cli import main
from groundstation.deck.upload import upload_verified
from neurocf_common.protocols import usb
from neurocf_common.protocols.usb_client import DeckClient, DeckError


def crc_field(blob: bytes) -> int:
    return int.from_bytes(blob[-4:], "little")


def cut_after(chunks: int, action):
    """An upload progress callback that runs ``action`` once ``chunks`` chunks are acknowledged."""
    seen = {"n": 0}

    def progress(_done: int, _total: int) -> None:
        seen["n"] += 1
        if seen["n"] == chunks:
            action()

    return progress


@pytest.fixture
def flash(tmp_path, deck_host, default_weights):
    """A flash file whose active slot holds the default model (generation 1): the 'old' weights."""
    path = tmp_path / "flash.bin"
    with DeckSim.start(path, lockstep_us=2000) as sim, DeckClient.open(sim.usb) as deck:
        upload_verified(deck, default_weights)
    return path


def assert_old_weights_active(flash, default_weights) -> None:
    with DeckSim.start(flash, lockstep_us=2000) as sim, DeckClient.open(sim.usb) as deck:
        ident = deck.identify()
        assert ident.blob_crc == crc_field(default_weights.blob) and ident.generation == 1
        assert deck.read_blob(usb.SLOT_ACTIVE) == default_weights.blob


def test_killing_deck_sim_between_chunks_keeps_the_old_weights(flash, default_weights, other_weights):
    sim = DeckSim.start(flash, lockstep_us=2000)
    try:
        with DeckClient.open(sim.usb, timeout_s=0.3) as deck:
            kill = cut_after(3, lambda: os.kill(sim.process.pid, signal.SIGKILL))
            with pytest.raises(DeckError, match="no answer|link broke"):
                upload_verified(deck, other_weights, progress=kill)
    finally:
        sim.stop()
    assert_old_weights_active(flash, default_weights)
    with DeckSim.start(flash, lockstep_us=2000) as sim, DeckClient.open(sim.usb) as deck:
        report = upload_verified(deck, other_weights)  # the interrupted slot is reused cleanly
        assert report.generation == 2 and deck.identify().blob_crc == crc_field(other_weights.blob)


def test_closing_the_port_mid_upload_keeps_the_old_weights(flash, default_weights, other_weights):
    with DeckSim.start(flash, lockstep_us=2000) as sim:
        deck = DeckClient.open(sim.usb)
        with pytest.raises(DeckError, match="link broke"):
            upload_verified(deck, other_weights, progress=cut_after(2, deck.close))
        # the deck is still up, half an upload staged: a new client sees the old weights running
        with DeckClient.open(sim.usb) as again:
            ident = again.identify()
            assert ident.blob_crc == crc_field(default_weights.blob) and ident.uploading
    assert_old_weights_active(flash, default_weights)


def test_cli_upload_cut_by_deck_death_fails_and_claims_nothing(
    flash, default_weights, other_weights, capsys, monkeypatch
):
    sim = DeckSim.start(flash, lockstep_us=2000)
    real = DeckClient.upload

    def upload_then_die(self, blob, chunk_size=usb.MAX_DATA, progress=None):
        def dying(done, total):
            if progress:
                progress(done, total)
            if done >= 4 * chunk_size:
                os.kill(sim.process.pid, signal.SIGKILL)

        return real(self, blob, chunk_size, dying)

    monkeypatch.setattr(DeckClient, "upload", upload_then_die)
    try:
        other = flash.parent / "other.snnw"
        other.write_bytes(other_weights.blob)
        code = main(["deck", "upload", str(other), "--port", sim.usb, "--timeout", "0.3"])
    finally:
        sim.stop()
    out = capsys.readouterr()
    assert code == 2 and "error:" in out.err and "uploaded" not in out.out
    assert_old_weights_active(flash, default_weights)
